"""A stacked linear layer with few outputs (a critic's one Q-value, an actor's mean and
log-std), its products arranged for the CPU's GEMM.

``torch.baddbmm(b, x, w)`` with ``w`` of shape ``(G, 256, 1)`` and its autograd backward
multiply with one or two columns: MKL's batched GEMM runs such products 4 to 13 times slower
than the same arithmetic with the long dimension as the output's (a 2-vCPU AMD EPYC, one
thread, G = 8, B = 256: forward 681 against 167 µs; the input gradient, an outer product,
568 against 51 µs; the weight gradient 857 against 64 µs;
``results/narrow_layer_timing_avx2.json``). This layer
computes the same sums (in another order, so values agree to rounding, not bit for bit):
forward ``(w^T x^T)^T + b``, input gradient ``dy w^T`` as a broadcast product at one output
and a GEMM at more, weight gradient ``(dy^T x)^T``.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

NARROW_OUTPUTS = 8  # [outputs] at most this many: the layer takes this path


class _NarrowLinear(torch.autograd.Function):
    """``x @ w + b`` per stack entry, for ``w`` of few columns.

    Under autocast the products run in ``x``'s dtype (bf16 after a bf16 layer), as
    ``baddbmm`` under autocast would; the gradients return in their inputs' dtypes.
    """

    @staticmethod
    def forward(ctx: Any, x: Tensor, w: Tensor, b: Tensor) -> Tensor:
        dtype = x.dtype
        with torch.autocast(x.device.type, enabled=False):
            wc, bc = w.to(dtype), b.to(dtype)
            y = torch.baddbmm(bc.mT, wc.mT, x.mT).mT.contiguous()
        ctx.save_for_backward(x, wc)
        ctx.dtypes = (w.dtype, b.dtype)
        return y

    @staticmethod
    def backward(ctx: Any, dy: Tensor) -> tuple[Tensor | None, Tensor | None, Tensor | None]:
        x, wc = ctx.saved_tensors
        w_dtype, b_dtype = ctx.dtypes
        dy = dy.to(x.dtype)  # so the input gradient is in x's dtype too
        dx = dw = db = None
        if ctx.needs_input_grad[0]:
            dx = dy * wc.mT if wc.shape[-1] == 1 else torch.bmm(dy, wc.mT)
        if ctx.needs_input_grad[1]:
            # contiguous: fused Adam reads a gradient in its parameter's layout
            dw = torch.bmm(dy.mT, x).mT.to(w_dtype).contiguous()
        if ctx.needs_input_grad[2]:
            db = dy.sum(dim=1, keepdim=True).to(b_dtype)
        return dx, dw, db


def narrow_linear(x: Tensor, w: Tensor, b: Tensor) -> Tensor:
    """``torch.baddbmm(b, x, w)`` for a layer of at most ``NARROW_OUTPUTS`` outputs.

    Args:
        x: (G, B, in).
        w: (G, in, out), out <= ``NARROW_OUTPUTS``.
        b: (G, 1, out).

    Returns:
        (G, B, out), contiguous.

    Raises:
        ValueError: ``w`` has more than ``NARROW_OUTPUTS`` columns.
    """
    if w.shape[-1] > NARROW_OUTPUTS:
        raise ValueError(f"narrow_linear takes at most {NARROW_OUTPUTS} outputs, not {w.shape[-1]}")
    out: Tensor = _NarrowLinear.apply(x, w, b)
    return out
