"""Studies built on calibration: data density (chapter 6) and the studies on
measured UR10 data (chapter 7b).
"""
from .density import DensityStudy, density_study
from .real_data import (
                        PoseDensityStudy,
                        SplitHarmonicsChoice,
                        SplitResult,
                        blocked_splits,
                        choose_split_harmonics,
                        harmonics_curve,
                        harmonics_ladder,
                        inner_splits,
                        plateau_sessions,
                        pose_density_study,
                        random_splits,
                        validation_study,
)

__all__ = ['blocked_splits', 'choose_split_harmonics', 'density_study', 'DensityStudy', 'harmonics_curve', 'harmonics_ladder', 'inner_splits', 'plateau_sessions', 'pose_density_study', 'PoseDensityStudy', 'random_splits', 'SplitHarmonicsChoice', 'SplitResult', 'validation_study']
