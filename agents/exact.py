"""Platform-independent actor inference: the same observation gives the same action, bit for
bit, on every CPU.

A float32 matrix product sums in an order that depends on the BLAS kernel the CPU selects
(AVX2, AVX-512, threads), so the last bits of an action, and from there a whole
trajectory, can differ between two machines running the same weights. Here every layer is
computed in fixed point with int64 arithmetic, which is exact and so independent of the
summation order: weights and activations are rounded to multiples of ``2**-FRAC`` (1e-6),
the dot products are integer sums, the biases are added in float64 (IEEE, exact
rounding), ReLU is exact, and the output's tanh is taken of a value rounded to the grid
and rounded back to it, so a last-ulp difference between two libm tanh implementations
can matter only at a grid boundary (about 1e-10 per action).

The network is a near-copy of the float32 one (actions differ by ~1e-5), not the same
function; the checkpoints are unchanged.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from bench.errors import BenchError

FRAC = 20  # fractional bits of the fixed-point grid (2**-20 ~ 1e-6)
ONE = 1 << FRAC
LIMIT = 1 << 62  # an integer sum must stay below this (int64 has 63 bits)


class ExactMLP:
    """(Linear, ReLU)* then Linear, tanh, from float weights, in exact fixed point."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]]) -> None:
        self.layers = []
        for w, b in layers:
            wq = np.rint(np.asarray(w, dtype=np.float64) * ONE).astype(np.int64)
            self.layers.append((wq, np.asarray(b, dtype=np.float64),
                                int(np.abs(wq).sum(axis=1).max())))

    @classmethod
    def of_torch(cls, net: Any) -> ExactMLP:
        """The exact copy of a torch (Linear, ReLU)* Linear, Tanh network."""
        from torch import nn

        return cls([(m.weight.detach().numpy(), m.bias.detach().numpy())
                    for m in net if isinstance(m, nn.Linear)])

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        a = np.rint(np.asarray(obs, dtype=np.float64).reshape(-1) * ONE).astype(np.int64)
        last = len(self.layers) - 1
        for i, (wq, b, rowsum) in enumerate(self.layers):
            if int(np.abs(a).max(initial=0)) * rowsum >= LIMIT:
                raise BenchError("actor activation too large for exact inference")
            z = (wq @ a).astype(np.float64) / float(ONE * ONE) + b  # exact int sum, then IEEE
            if i < last:
                a = np.rint(np.maximum(z, 0.0) * ONE).astype(np.int64)
            else:
                zq = np.rint(z * ONE) / ONE
                t = np.array([math.tanh(float(v)) for v in zq])
                return np.rint(t * ONE) / ONE
        raise BenchError("actor has no layers")
