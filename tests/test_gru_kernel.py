"""The C++ sequence GRU (training.gru_kernel) against torch.nn.GRU: outputs and every gradient."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from spill_hls import _core
from spill_hls.training.gru_kernel import gru_sequence


def _both(batch: int, ticks: int, inputs: int, hidden: int, dtype: torch.dtype = torch.float32):
    torch.manual_seed(batch * 100 + hidden)
    gru = nn.GRU(inputs, hidden, batch_first=True).to(dtype)
    with torch.no_grad():
        for p in gru.parameters():
            p.mul_(2.0)  # larger weights: the gates leave their linear range
    x = torch.randn(batch, ticks, inputs, dtype=dtype, requires_grad=True)
    weights = [gru.weight_ih_l0, gru.weight_hh_l0, gru.bias_ih_l0, gru.bias_hh_l0]
    probe = torch.randn(batch, ticks, hidden, dtype=dtype)
    ref = gru(x)[0]
    ref_grads = torch.autograd.grad((ref * probe).sum(), [x, *weights])
    out = gru_sequence(x, *weights)
    grads = torch.autograd.grad((out * probe).sum(), [x, *weights])
    return ref, ref_grads, out, grads


@pytest.mark.parametrize("batch,hidden", [(11, 5), (8, 16), (3, 64)])
def test_kernel_matches_torch_gru(batch: int, hidden: int) -> None:
    """Batches that fill no lane block, odd sizes (the matvec and tile remainders), full BPTT."""
    ref, ref_grads, out, grads = _both(batch, 37, 2, hidden)
    assert out.shape == ref.shape
    torch.testing.assert_close(out, ref, rtol=0, atol=2e-6)
    for name, a, b in zip(("x", "w_ih", "w_hh", "b_ih", "b_hh"), grads, ref_grads, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-5, msg=f"gradient on {name}")


def test_threads_split_sequences_to_float_rounding(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two threads give what one gives: the sequences are split, the sums are taken in one order."""
    runs = []
    for n in ("1", "2"):
        monkeypatch.setenv("SPILL_HLS_KERNEL_THREADS", n)
        runs.append(_both(21, 19, 3, 7)[2:])
    (out1, g1), (out2, g2) = runs
    assert torch.equal(out1, out2)  # each sequence's forward is the same arithmetic
    for a, b in zip(g1, g2, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-5)


def test_float64_falls_back_to_torch() -> None:
    ref, ref_grads, out, grads = _both(4, 9, 2, 6, torch.float64)
    torch.testing.assert_close(out, ref)
    for a, b in zip(grads, ref_grads, strict=True):
        torch.testing.assert_close(a, b)


def test_kernel_refuses_bad_shapes() -> None:
    x = torch.zeros(2, 5, 2).numpy()
    w_ih, w_hh, b = torch.zeros(12, 2).numpy(), torch.zeros(12, 4).numpy(), torch.zeros(12).numpy()
    with pytest.raises(ValueError, match="w_hh"):
        _core.training.gru_forward(x, w_ih, torch.zeros(12, 3).numpy(), b, b)
    with pytest.raises(ValueError, match="w_ih"):
        _core.training.gru_forward(x, torch.zeros(12, 3).numpy(), w_hh, b, b)
    with pytest.raises(ValueError, match="threads"):
        _core.training.gru_forward(x, w_ih, w_hh, b, b, threads=0)
    hs, cache = _core.training.gru_forward(x, w_ih, w_hh, b, b)
    with pytest.raises(ValueError, match="cache"):
        _core.training.gru_backward(hs, x, cache[:-1], w_ih, w_hh, b, b)
