"""Probe: train a GRU by imitating the oracle (DAgger) instead of backpropagating through the loop.

The oracle's action is a pure function of the spill's disturbance, so it is a target for every
tick whatever state the loop is in. Each round rolls the training spills out under a mixture
beta * oracle + (1 - beta) * student (beta falls from 1 to 0 over --mix rounds), keeps the last
--keep rounds of (error, applied previous action) sequences, and fits the student to the
oracle's actions by mean squared error on whole sequences (teacher forcing, torch.nn.GRU with
the student's own weights). Actions are trained in units of --sig amperes and folded back into
the weights, so the controller keeps the paper's 9H^2 + 9H + 1 parameters.
Usage: python bench/probe_imitation.py --hidden 16 --rounds 16 --mix 12
"""

from __future__ import annotations

import argparse
import copy
import time

import torch
from torch import nn
from torch.func import functional_call

from spill_hls.controllers import GRUController
from spill_hls.controllers.baselines import oracle_actions
from spill_hls.loop import run_loop
from spill_hls.sim.sets import training_seeds, validation_seeds
from spill_hls.training.evaluate import per_spill_sdf
from spill_hls.training.spills import draw, subset


def folded(student: GRUController, sig: float) -> GRUController:
    """The student with its action scale folded into the weights (a plain GRUController)."""
    out = copy.deepcopy(student)
    with torch.no_grad():
        out.embed_action.weight /= sig
        out.head.weight *= sig
        out.head.bias *= sig
    return out.eval()


def sequence_actions(
    student: GRUController, gru: nn.GRU, err: torch.Tensor, prev: torch.Tensor, sig: float
) -> torch.Tensor:
    """Teacher-forced actions (B, T) of the student for inputs err and prev (B, T)."""
    x = torch.cat(
        [student.embed_error(err.unsqueeze(-1)), student.embed_action(prev.unsqueeze(-1) / sig)], -1
    )
    cell = student.cell
    weights = {
        "weight_ih_l0": cell.weight_ih,
        "weight_hh_l0": cell.weight_hh,
        "bias_ih_l0": cell.bias_ih,
        "bias_hh_l0": cell.bias_hh,
    }
    h, _ = functional_call(gru, weights, (x,))
    return sig * student.head(h).squeeze(-1)


class Mixture:
    """beta * oracle + (1 - beta) * student; the student is told the action actually applied."""

    def __init__(self, student: GRUController, oracle: torch.Tensor, beta: float) -> None:
        self.student, self.oracle, self.beta = student, oracle, beta

    def reset(self, spills) -> None:
        self.student.reset(spills)
        self.k = 0

    def step(self, s: torch.Tensor) -> torch.Tensor:
        a = self.beta * self.oracle[:, self.k] + (1 - self.beta) * self.student.step(s)
        self.student._prev_action = a.unsqueeze(-1)
        self.k += 1
        return a


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--hidden", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=16)
    ap.add_argument("--mix", type=int, default=12, help="rounds over which beta falls to 0")
    ap.add_argument("--steps", type=int, default=200, help="Adam steps per round")
    ap.add_argument("--keep", type=int, default=4, help="rounds of rollouts kept")
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--sig", type=float, default=4.0, help="action unit (A) while training")
    ap.add_argument("--train-spills", type=int, default=1000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    student = GRUController(hidden=args.hidden)
    gru = nn.GRU(2 * args.hidden, args.hidden, batch_first=True)
    train = draw(training_seeds(args.train_spills))
    target = oracle_actions(train)
    mask = torch.ones_like(target)
    mask[:, target.shape[1] - train.config.latency :] = 0  # actions after the spill do nothing
    val = validation_seeds(200)
    with torch.no_grad():  # the teacher-forced sequence must be the controller's own step
        res = run_loop(folded(student, args.sig), subset(train, range(4)))
        prev = torch.cat([torch.zeros_like(res.action[:, :1]), res.action[:, :-1]], 1)
        gap = float(
            (sequence_actions(student, gru, res.intensity - 1.0, prev, args.sig) - res.action).abs().max()
        )
    if gap > 1e-4:
        raise SystemExit(f"sequence form differs from GRUController.step by {gap:.2e} A")
    opt = torch.optim.Adam(student.parameters(), lr=args.lr)
    data: list[tuple[torch.Tensor, torch.Tensor]] = []
    t0 = time.perf_counter()
    print("| round | beta | rollout SDF | fit mse (A^2) | student alone, val SDF (200) | wall |")
    print("|---|---|---|---|---|---|")
    for rnd in range(args.rounds):
        beta = max(0.0, 1.0 - rnd / args.mix)
        with torch.no_grad():
            res = run_loop(Mixture(folded(student, args.sig), target, beta), train)
        prev = torch.cat([torch.zeros_like(res.action[:, :1]), res.action[:, :-1]], 1)
        data = (data + [(res.intensity - 1.0, prev)])[-args.keep :]
        err, prv = torch.cat([d[0] for d in data]), torch.cat([d[1] for d in data])
        tgt, msk = target.repeat(len(data), 1), mask.repeat(len(data), 1)
        for _ in range(args.steps):
            idx = torch.randint(0, err.shape[0], (128,))
            out = sequence_actions(student, gru, err[idx], prv[idx], args.sig)
            loss = ((out - tgt[idx]) ** 2 * msk[idx]).mean()
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(student.parameters(), 1.0)
            opt.step()
        v = float(per_spill_sdf(folded(student, args.sig), val).mean())
        print(
            f"| {rnd} | {beta:.2f} | {float(res.sdf.mean()):.3f} | {float(loss.detach()):.3f} | {v:.3f} | "
            f"{time.perf_counter() - t0:.0f} s |",
            flush=True,
        )


if __name__ == "__main__":
    main()
