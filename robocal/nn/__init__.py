"""Feed-forward networks (torch): the paper's MLP and its training, many
networks trained at once in compiled code, the network search, sequence
models and a Gaussian process.
"""
from .gp import GaussianProcess, coverage, ensemble_spread, fit_gp, rbf_kernel
from .mlp import (
                  NetworkConfig,
                  Normalizer,
                  TrainedNetwork,
                  TrainingHistory,
                  build_mlp,
                  mse_axis_mm2,
                  torch_generator,
                  train_network,
)
from .population import Population, train_population
from .search import SearchResult, SearchSpace, search_networks, split_validation
from .sequence import (
                  SequenceModel,
                  commanded_directions,
                  direction_features,
                  fit_sequence,
                  sequence_windows,
)

#: Earlier name of :func:`train_population` (the networks of a deep ensemble).
train_batched = train_population

__all__ = ['build_mlp', 'commanded_directions', 'coverage', 'direction_features', 'ensemble_spread', 'fit_gp', 'fit_sequence', 'GaussianProcess', 'mse_axis_mm2', 'NetworkConfig', 'Normalizer', 'Population', 'rbf_kernel', 'search_networks', 'SearchResult', 'SearchSpace', 'sequence_windows', 'SequenceModel', 'split_validation', 'torch_generator', 'train_batched', 'train_network', 'train_population', 'TrainedNetwork', 'TrainingHistory']
