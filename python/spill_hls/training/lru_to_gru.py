"""A GRU that starts as an LRU's modes: the linear recurrence a distilled LRU found, in a GRU's cell.

Why: distilled from the observer from a random start, GRUs of 16 and 64 units stop near 0.80 SDF
(they underfit, bench/results/observer.md), while an LRU, whose damped complex modes hold the
mains lines from the start, reaches 0.87. A GRU cell holds an LRU exactly in its linear regime:
with its reset gate open (r = 1), its update gate shut (z = 0) and its candidate's recurrent
weights the modes' 2x2 rotation-scale blocks, h <- tanh(W_hn h + W_in x) is the LRU's
z <- lambda z + b.u for small h. So a GRU with 2 units per mode starts where the LRU's linear part
is, and DAgger (`distill(..., start=gru_from_lru(...))`) then trains it as any GRU.

Each mode's state is scaled to `state_rms` on the LRU's closed-loop trajectories (small enough for
the tanh to be nearly linear, large enough for the fixed-point state to resolve it), and the head
is the ridge fit of the LRU's actions on those states: the LRU's tanh readout has no GRU
counterpart, and an unregularised fit cancels large weights against each other (head norms in
the thousands, which no fixed-point state survives).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from spill_hls.controllers import GRUController, LRUController
from spill_hls.controllers.lru import ACTION_SCALE
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig
from spill_hls.sim.sets import training_seeds
from spill_hls.training.spills import draw

#: Gate biases that open r (sigmoid(10) = 1 - 5e-5) and shut z.
GATE_BIAS = 10.0


class _StateRecorder:
    """The LRU as the one closed loop (`spill_hls.loop.run_loop`) drives it, keeping its mode
    states after every step."""

    def __init__(self, lru: LRUController) -> None:
        self.lru = lru
        self.states: list[torch.Tensor] = []

    def reset(self, spills: SpillBatch) -> None:
        self.lru.reset(spills)
        self.states = []

    def step(self, s: torch.Tensor) -> torch.Tensor:
        action = self.lru.step(s)
        self.states.append(self.lru.mode_states())
        return action


@torch.no_grad()
def lru_states(
    lru: LRUController, seeds: Sequence[int], config: SpillConfig | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """The LRU in the closed loop on `seeds`: its mode states (N, 2 * modes: real parts, then
    imaginary) and its (limited) actions (N,), every tick of every spill, float64."""
    recorder = _StateRecorder(lru.eval())
    result = run_loop(recorder, draw(list(seeds), config))
    states = torch.stack(recorder.states, 1).reshape(-1, 2 * lru.modes)
    return states.double(), result.action.reshape(-1).double()


def gru_from_lru(
    lru: LRUController,
    *,
    seeds: Sequence[int] | None = None,
    config: SpillConfig | None = None,
    state_rms: float = 0.2,
    ridge: float = 1e-5,
) -> tuple[GRUController, dict[str, float]]:
    """A GRU with 2 x lru.modes units that computes the LRU's modes, and what its head fit left.

    `seeds`: the spills whose LRU trajectories scale the modes and fit the head (200 training
    spills by default); `ridge`: the head's ridge weight per sample on the scaled states.
    Returns the GRU and {"head_rms_residual", "action_rms", "head_norm"} (A, A, A per unit).
    """
    if not (0 < state_rms < 1):
        raise ValueError(f"state_rms must be in (0, 1) (the cell's tanh range), got {state_rms}")
    if not ridge >= 0:
        raise ValueError(f"ridge must be >= 0, got {ridge}")
    z, actions = lru_states(lru, training_seeds(200) if seeds is None else seeds, config)
    m = lru.modes
    mode_rms = (z[:, :m].square() + z[:, m:].square()).mean(0).div(2).sqrt().clamp_min(1e-9)
    scale = torch.cat([state_rms / mode_rms] * 2)  # the same for a mode's two states: W_hn commutes
    x = torch.cat([z * scale, torch.ones(z.shape[0], 1, dtype=z.dtype)], 1)
    gram = x.T @ x
    penalty = ridge * x.shape[0] * torch.eye(gram.shape[0], dtype=gram.dtype)
    penalty[-1, -1] = 0.0  # the head's bias is not shrunk
    head = torch.linalg.solve(gram + penalty, x.T @ actions)
    gru = GRUController(hidden=2 * m, clip=lru.clip)
    hid = gru.hidden
    lam, gain = (t.detach() for t in lru.poles())
    drive = torch.cat([gain[:, None] * lru.b_re.detach(), gain[:, None] * lru.b_im.detach()])  # (2m, 2)
    with torch.no_grad():
        for p in gru.parameters():
            p.zero_()
        # h' = (1 - z0) tanh(r0 W_hn h + W_in x) + z0 h with the gates' leaks r0 = 1 - z0 = sigmoid(10):
        # W_hn and W_in are divided by them so that the cell's linear part is the LRU's exactly
        leak = torch.sigmoid(torch.tensor(-GATE_BIAS, dtype=torch.float64))
        gru.embed_error.weight[:, 0] = (scale * drive[:, 0] / (1 - leak)).float()
        gru.embed_action.weight[:, 0] = (scale * ACTION_SCALE * drive[:, 1] / (1 - leak)).float()
        eye = torch.eye(hid)
        gru.cell.weight_ih[2 * hid :] = torch.cat([eye, eye], 1)  # n sees both embeddings, unmixed
        gru.cell.bias_ih[:hid] = GATE_BIAS  # r open
        gru.cell.bias_ih[hid : 2 * hid] = -GATE_BIAS  # z shut
        re, im = torch.diag(lam.real.double()), torch.diag(lam.imag.double())
        blocks = torch.cat([torch.cat([re, -im], 1), torch.cat([im, re], 1)])
        eye2 = torch.eye(hid, dtype=torch.float64)
        gru.cell.weight_hh[2 * hid :] = ((blocks - leak * eye2) / (1 - leak) ** 2).float()
        gru.head.weight[0] = head[:-1].float()
        gru.head.bias[0] = float(head[-1])
    fit = {
        "head_rms_residual": float((actions - x @ head).std()),
        "action_rms": float(actions.std()),
        "head_norm": float(head[:-1].norm()),
    }
    return gru.eval(), fit
