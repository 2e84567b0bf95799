"""A trained MLP evaluated so that each row's output is the same bits whatever batch it is computed in.

torch's ``Linear`` is a BLAS matrix product, whose order of summation depends on the batch's shape
(a batch of one takes another kernel than a batch of 500): the same observation scored alone and
inside its episode's batch differed by up to 3.8e-6 (dqn's Q-gap, ``test``[:3]), so a release
decided on a whole recorded sequence at once could differ from the one the policy takes step by step.  ``Network`` holds an
MLP's parameters as float64 arrays and evaluates a batch of rows (float32 observations) with:

* ``linear`` (numba, no ``fastmath``): for each row, ``out[o] = bias[o]``, then for ``j = 0, 1, ...,
  inputs - 1`` in turn ``out[o] = out[o] + x[j] * weight[o, j]``, every product and every sum
  rounded once (IEEE 754 double precision), never fused into a multiply-add -- the same operations
  in the same order for every row, whatever the other rows (``tests/test_batched_scoring.py``
  checks it against the same sum written as numpy operations);
* element by element: the standardisation ``(x - mean) / std`` and ReLU (basic IEEE arithmetic),
  tanh and the scores' exp (``AgentPolicy``, ``ClassifierPolicy``) by numpy, whose SIMD loops
  compute every element of a contiguous array, its tail included, with the same routine (numpy's
  implementation, not its documented promise: the tests' bit equality checks it).

``Lstm`` steps one torch ``nn.LSTM`` layer the same way (its two projections by ``linear``, the
gates element by element), so RecurrentPPO's actor scored step by step for one episode and in
lockstep over many episodes (selection) gives the same bits too.

So row k of a batch equals the same input evaluated as a batch of one, bit for bit, on any machine.
Across machines the linear layers, ReLU and the standardisation give the same bits too; tanh and
exp may differ in the last bit (numpy picks its SIMD kernels by the CPU).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def linear(x: np.ndarray, weight_t: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """``x @ weight_t + bias`` (x (rows, inputs), weight_t (inputs, outputs)), each output summed
    from the bias through the inputs in their order (module docstring)."""
    rows, inputs = x.shape
    outputs = bias.shape[0]
    out = np.empty((rows, outputs))
    for n in range(rows):
        for o in range(outputs):
            out[n, o] = bias[o]
        for j in range(inputs):
            xj = x[n, j]
            for o in range(outputs):
                out[n, o] += xj * weight_t[j, o]
    return out


@numba.njit(cache=True)
def group_means(values: np.ndarray, groups: int) -> np.ndarray:
    """The mean over ``groups`` of each row of ``values`` (rows, groups x width), read as (rows,
    groups, width): summed group after group, then divided by ``groups`` (QR-DQN's Q-values from
    its quantiles)."""
    rows = values.shape[0]
    width = values.shape[1] // groups
    out = np.zeros((rows, width))
    for n in range(rows):
        for g in range(groups):
            for a in range(width):
                out[n, a] += values[n, g * width + a]
        for a in range(width):
            out[n, a] /= groups
    return out


class Network:
    """An MLP's layers (``("standardize", mean, std)``, ``("linear", weight_t, bias)``,
    ``("relu",)``, ``("tanh",)``, in order) evaluated row by row (module docstring)."""

    def __init__(self, layers: list[tuple]):
        self.layers = layers

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The outputs (rows, outputs) float64 of the rows of ``x`` (rows, inputs; a window
        observation's rows are flattened, as ``Standardize`` and SB3's ``FlattenExtractor`` do)."""
        x = np.asarray(x, dtype=np.float32)
        h = x.reshape(len(x), -1).astype(np.float64)
        for kind, *parameters in self.layers:
            if kind == "standardize":
                mean, std = parameters
                h = (h - mean) / std
            elif kind == "linear":
                h = linear(h, *parameters)
            elif kind == "relu":
                h = np.maximum(h, 0.0)
            elif kind == "tanh":
                h = np.tanh(h)
        return h


def network_of(*modules, standardize: tuple[np.ndarray, np.ndarray] | None = None) -> Network:
    """The ``Network`` of torch modules applied in turn (``nn.Sequential`` of ``Linear``, ``ReLU``,
    ``Tanh``, ``Flatten``, ``Identity``; SB3's ``FlattenExtractor``), their parameters as they are
    now, after the standardisation ``standardize`` = (mean, std) when given; any other module
    raises ValueError (a layer it cannot evaluate is not skipped)."""
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from torch import nn

    def as_array(tensor) -> np.ndarray:
        return tensor.detach().cpu().numpy().astype(np.float64)

    layers: list[tuple] = []
    if standardize is not None:
        layers.append(("standardize", *(np.asarray(a, np.float64) for a in standardize)))

    def add(module) -> None:
        if isinstance(module, nn.Sequential):
            for child in module:
                add(child)
        elif isinstance(module, nn.Linear):
            bias = as_array(module.bias) if module.bias is not None else np.zeros(module.out_features)
            layers.append(("linear", np.ascontiguousarray(as_array(module.weight).T), bias))
        elif isinstance(module, nn.ReLU):
            layers.append(("relu",))
        elif isinstance(module, nn.Tanh):
            layers.append(("tanh",))
        elif not isinstance(module, (nn.Flatten, nn.Identity, FlattenExtractor)):  # identities on (rows, inputs)
            raise ValueError(f"batch-invariant scoring cannot evaluate a {type(module).__name__} layer")

    for module in modules:
        add(module)
    return Network(layers)


class Lstm:
    """One ``nn.LSTM`` layer stepped row by row, as torch defines it: ``z = x W_ihᵀ + b_ih + h W_hhᵀ +
    b_hh`` (each projection by ``linear``), cut into the input, forget, cell and output gates
    ``i, f, g, o``; ``c' = σ(f) c + σ(i) tanh(g)``, ``h' = σ(o) tanh(c')`` with ``σ(z) = 1 / (1 +
    e^-z)``, element by element in float64."""

    def __init__(self, weight_ih_t: np.ndarray, weight_hh_t: np.ndarray, bias_ih: np.ndarray, bias_hh: np.ndarray):
        self.weight_ih_t, self.weight_hh_t, self.bias_ih, self.bias_hh = weight_ih_t, weight_hh_t, bias_ih, bias_hh
        self.hidden = weight_hh_t.shape[0]

    def step(self, x: np.ndarray, h: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The next (hidden, cell) states (rows, hidden) of inputs ``x`` (rows, inputs) float64."""
        z = linear(x, self.weight_ih_t, self.bias_ih) + linear(h, self.weight_hh_t, self.bias_hh)
        n = self.hidden
        i, f = 1.0 / (1.0 + np.exp(-z[:, :n])), 1.0 / (1.0 + np.exp(-z[:, n:2 * n]))
        g, o = np.tanh(z[:, 2 * n:3 * n]), 1.0 / (1.0 + np.exp(-z[:, 3 * n:]))
        c_next = f * c + i * g
        return o * np.tanh(c_next), c_next


def lstm_of(module) -> Lstm:
    """The ``Lstm`` of a one-layer, one-direction torch ``nn.LSTM`` (its parameters as they are now);
    any other is a ValueError."""
    if module.num_layers != 1 or module.bidirectional or module.proj_size or module.batch_first:
        raise ValueError("batch-invariant scoring steps a one-layer, one-direction LSTM only")
    weights = {name: tensor.detach().cpu().numpy().astype(np.float64) for name, tensor in module.named_parameters()}
    return Lstm(np.ascontiguousarray(weights["weight_ih_l0"].T), np.ascontiguousarray(weights["weight_hh_l0"].T),
                weights["bias_ih_l0"], weights["bias_hh_l0"])
