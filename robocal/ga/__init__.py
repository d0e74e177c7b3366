"""The genetic algorithm: DEAP-style operators (``init_*``, ``sel_*``, ``cx_*``,
``mut_*``, ``repair_*``) and the evolution loop.
"""
from .algorithm import PAPER_GA_DEFAULTS, GAOptions, GAResult, evolve, evolve_paper
from .operators import (
                        cx_blend,
                        cx_line,
                        cx_sbx,
                        cx_uniform,
                        init_uniform,
                        mapped,
                        mut_correlated,
                        mut_gaussian,
                        one_fifth_rule,
                        repair_reflect,
                        sel_best,
                        sel_tournament,
                        sel_truncation,
)

__all__ = ['cx_blend', 'cx_line', 'cx_sbx', 'cx_uniform', 'evolve', 'evolve_paper', 'GAOptions', 'GAResult', 'init_uniform', 'mapped', 'mut_correlated', 'mut_gaussian', 'one_fifth_rule', 'PAPER_GA_DEFAULTS', 'repair_reflect', 'sel_best', 'sel_tournament', 'sel_truncation']
