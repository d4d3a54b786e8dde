"""The narrow last layer computes ``baddbmm``'s product and gradients, in layouts the
optimiser reads correctly, at fp32 and under bf16 autocast."""

import pytest
import torch

from hfbench.training.batched.narrow_linear import NARROW_OUTPUTS, narrow_linear


def _operands(groups: int, outputs: int, seed: int = 0) -> tuple[torch.Tensor, ...]:
    g = torch.Generator().manual_seed(seed)
    x = torch.relu(torch.randn(groups, 64, 32, generator=g)).requires_grad_()
    w = torch.randn(groups, 32, outputs, generator=g).requires_grad_()
    b = torch.randn(groups, 1, outputs, generator=g).requires_grad_()
    dy = torch.randn(groups, 64, outputs, generator=g)
    return x, w, b, dy


@pytest.mark.parametrize("outputs", [1, 2, NARROW_OUTPUTS])
def test_it_equals_baddbmm_and_its_gradients(outputs):
    x, w, b, dy = _operands(3, outputs)
    expected = torch.baddbmm(b, x, w)
    expected_grads = torch.autograd.grad(expected, (x, w, b), dy)
    got = narrow_linear(x, w, b)
    grads = torch.autograd.grad(got, (x, w, b), dy)
    torch.testing.assert_close(got, expected, rtol=1e-5, atol=1e-5)
    for value, reference in zip(grads, expected_grads, strict=True):
        torch.testing.assert_close(value, reference, rtol=1e-5, atol=1e-5)
        # Fused Adam applies a strided gradient in the wrong order (found the hard way).
        assert value.is_contiguous()
    assert got.is_contiguous()


def test_only_the_gradients_asked_for_are_computed():
    x, w, b, dy = _operands(2, 1)
    grad_w = torch.autograd.grad(narrow_linear(x.detach(), w, b), w, dy)[0]
    torch.testing.assert_close(grad_w, torch.autograd.grad(torch.baddbmm(b, x, w), w, dy)[0])


def test_under_bf16_autocast_it_computes_in_bf16_and_returns_gradients_in_fp32():
    x, w, b, dy = _operands(2, 2)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        hidden = torch.baddbmm(torch.zeros(2, 1, 32), x, torch.eye(32).expand(2, 32, 32))
        got = narrow_linear(hidden, w, b)
        expected = torch.baddbmm(b, hidden, w)
    assert got.dtype == expected.dtype == torch.bfloat16
    torch.testing.assert_close(got.float(), expected.float(), rtol=2e-2, atol=5e-2)
    grad_w, grad_b = torch.autograd.grad(got, (w, b), dy.to(torch.bfloat16))
    assert grad_w.dtype == grad_b.dtype == torch.float32


def test_a_wide_layer_is_refused():
    x, w, b, _ = _operands(1, NARROW_OUTPUTS + 1)
    with pytest.raises(ValueError, match="at most"):
        narrow_linear(x, w, b)
