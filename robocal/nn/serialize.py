"""Saving the torch networks of calibration results as plain arrays.

:func:`robocal.save_result` writes results as JSON; a network
(``torch.nn.Sequential`` of ``Linear`` layers and the activations of
:data:`robocal.nn.mlp.ACTIVATIONS`) is stored layer by layer, weights and biases
as arrays (:mod:`robocal.calibration.persistence` writes them), and rebuilt with
the same dtype on loading. Other torch modules
are refused with the path of the value.
"""
from __future__ import annotations

import numpy as np
import torch

from .mlp import ACTIVATIONS

#: activation classes by name (the only non-Linear layers a saved network may hold)
_ACTIVATION_CLASSES = {cls.__name__: cls for cls in ACTIVATIONS.values()}


def sequential_out(model: torch.nn.Sequential, where: str) -> list:
    """A ``Sequential`` -> ``[{layer type: parameters}, ...]``, weights and biases as numpy
    arrays (``where``: the value's path, for the error a layer of another type raises).
    """
    layers = []
    for k, layer in enumerate(model):
        if isinstance(layer, torch.nn.Linear):
            params = {name: p.detach().cpu().numpy()
                      for name, p in (("weight", layer.weight), ("bias", layer.bias))
                      if p is not None}
            layers.append({"Linear": params})
        elif type(layer).__name__ in _ACTIVATION_CLASSES and \
                isinstance(layer, _ACTIVATION_CLASSES[type(layer).__name__]):
            layers.append({type(layer).__name__: {}})
        else:
            raise ValueError(f"{where}[{k}]: cannot save a torch layer of type "
                             f"{type(layer).__qualname__} (Linear and "
                             f"{sorted(_ACTIVATION_CLASSES)} only)")
    return layers


def sequential_in(layers: list) -> torch.nn.Sequential:
    """Inverse of :func:`sequential_out`.

    Refuses (``ValueError`` naming the layer) anything :func:`sequential_out`
    does not write: unknown layer types or keys, weights that are not 2-D
    floating-point arrays, biases that do not match them, and consecutive
    ``Linear`` layers whose sizes do not chain.
    """
    if not isinstance(layers, list):
        raise ValueError(f"stored network: expected a list of layers, got {type(layers).__name__}")
    modules, width = [], None
    for k, spec in enumerate(layers):
        if not isinstance(spec, dict) or len(spec) != 1:
            raise ValueError(f"stored network layer {k}: expected one {{type: parameters}} entry")
        (name, params), = spec.items()
        if not isinstance(params, dict):
            raise ValueError(f"stored network layer {k}: expected a dict of parameters")
        if name == "Linear":
            unknown = sorted(set(params) - {"weight", "bias"})
            if unknown or "weight" not in params:
                raise ValueError(f"stored network layer {k}: a Linear layer has a weight and "
                                 f"optionally a bias, got keys {sorted(params)}")
            weight = params["weight"]
            if not isinstance(weight, np.ndarray) or weight.ndim != 2 or \
                    weight.dtype.kind != "f" or 0 in weight.shape:
                raise ValueError(f"stored network layer {k}: weight: expected a 2-D float "
                                 f"array, got {_describe(weight)}")
            if width is not None and weight.shape[1] != width:
                raise ValueError(f"stored network layer {k}: takes {weight.shape[1]} inputs, "
                                 f"but the layer before gives {width}")
            width = weight.shape[0]
            bias = params.get("bias")
            if bias is not None:
                if not isinstance(bias, np.ndarray) or bias.shape != (weight.shape[0],) or \
                        bias.dtype != weight.dtype:
                    raise ValueError(f"stored network layer {k}: bias: expected shape "
                                     f"({weight.shape[0]},) of dtype {weight.dtype}, got "
                                     f"{_describe(bias)}")
            t = torch.as_tensor(weight)
            lin = torch.nn.Linear(weight.shape[1], weight.shape[0], bias=bias is not None,
                                  dtype=t.dtype)
            with torch.no_grad():
                lin.weight.copy_(t)
                if bias is not None:
                    lin.bias.copy_(torch.as_tensor(bias))
            modules.append(lin)
        elif name in _ACTIVATION_CLASSES:
            if params:
                raise ValueError(f"stored network layer {k}: activation {name} takes no "
                                 f"parameters, got keys {sorted(params)}")
            modules.append(_ACTIVATION_CLASSES[name]())
        else:
            raise ValueError(f"stored network layer {k}: unknown layer type {name!r}")
    return torch.nn.Sequential(*modules)


def _describe(a) -> str:
    if isinstance(a, np.ndarray):
        return f"shape {a.shape} of dtype {a.dtype}"
    return type(a).__name__
