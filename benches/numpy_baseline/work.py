"""How many utility rows each exhaustive search computes on an instance.

A *row* is one hypothesis' utilities over U^H in one state (|U^H| utilities and, for
the likelihood's normaliser, as many exps): the unit docs/planner.md counts the
planner's work in. Splitting a time ratio into rows × time per row separates the
algorithm (how many rows) from the implementation (how fast each is computed).

- The numpy port computes, at every step of every sequence, a row for every followed
  φ* (one rollout each) and every hypothesis of Φ.
- Coax's `exhaustive` steps each prefix once (its extensions share its rollouts), and
  within a prefix one *branch* per distinct response history of the φ*; a branch
  computes a row per hypothesis its belief gives mass (docs/planner.md, "Objective").
  Its count is derived here from the port's own responses, assuming every sequence
  is feasible (Coax skips the subtree of an infeasible prefix, numpy its rest).
"""

from __future__ import annotations

import numpy as np

import exhaustive as ex


def distinct_per_row(ids: np.ndarray) -> np.ndarray:
    """The number of distinct values in each row of an integer array."""
    s = np.sort(ids, axis=1)
    return 1 + (np.diff(s, axis=1) != 0).sum(axis=1)


def branch_steps(inst: ex.Instance, sequences: np.ndarray) -> int:
    """Σ over the steps Coax takes (each prefix's once) of its branches' count.

    Step n lies in stage k = n // hold; of all sequences with the same first k + 1
    actions, only the lexicographically first (all later actions 0) is counted.
    """
    n_members = len(ex.followed(inst.prior).index)
    history = np.zeros((len(sequences), n_members), dtype=np.int64)
    total = 0

    def on_step(step: int, q: np.ndarray) -> None:
        nonlocal history, total
        k = step // inst.hold
        first_of_prefix = (sequences[:, k + 1:] == 0).all(axis=1)
        total += int(distinct_per_row(history)[first_of_prefix].sum())
        # The new history of each member: (old history, response), relabelled small.
        pairs = history * len(inst.human_actions) + q
        history = np.unique(pairs, return_inverse=True)[1].reshape(pairs.shape)

    ex.evaluate_many(inst, sequences, on_step=on_step)
    return total


def rows(inst: ex.Instance, chunk: int = 81) -> dict:
    """Utility rows of the numpy port and of Coax's `exhaustive` on `inst`."""
    sequences = ex.all_sequences(inst)
    steps = inst.horizon * inst.hold
    n_members = len(ex.followed(inst.prior).index)
    n_phi = len(inst.prior)
    branches = sum(branch_steps(inst, sequences[i:i + chunk]) for i in range(0, len(sequences), chunk))
    return {
        "numpy": len(sequences) * steps * n_members * n_phi,
        # A bound: a branch's belief may lose mass to underflow, and then fewer rows.
        "coax": branches * int((inst.prior > 0).sum()),
        "coax_branch_steps": branches,
    }
