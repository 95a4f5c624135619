"""``bench prune``: drop the artifacts of a grid's finished stages that nothing still to run
needs (the expert demos and trained policies, by default), keeping every run's record and
each stage's meta, log and training record, so that the report renders as before.

A pruned stage stays done (:func:`bench.engine.execute.pruned_inputs`): a later run computes it
again, with the same key and so the same numbers, only if a stage still to run needs it,
e.g. a new cell of a widened grid.
"""

from __future__ import annotations

from dataclasses import dataclass

from bench.engine.plan import Plan
from bench.storage.store import Store, is_pruned

PRUNABLE = ("demos", "fit", "train")
DEFAULT_KINDS = ("demos", "train")
"""Fits are kept by default: they carry the learned terms (``Method.outputs``) that task
figures draw."""


@dataclass
class Pruned:
    """What a prune did: stages pruned, bytes freed, stages kept because a stage still to
    run needs them."""

    stages: int = 0
    bytes: int = 0
    kept: int = 0


def prune(plan: Plan, store: Store, kinds=DEFAULT_KINDS, dry_run: bool = False) -> Pruned:
    """Prune every finished, intact stage of ``kinds`` whose users in ``plan`` are all done;
    the caller holds the store lock (unless ``dry_run``, which only counts)."""
    bad = sorted(set(kinds) - set(PRUNABLE))
    if bad:
        raise ValueError(f"kinds: {bad} cannot be pruned; choose among {list(PRUNABLE)}")
    done = {k for k, s in plan.stages.items() if store.is_done(s)}
    users: dict[str, list[str]] = {}
    for key, stage in plan.stages.items():
        for dep in stage.deps.values():
            users.setdefault(dep, []).append(key)
    out = Pruned()
    for key, stage in plan.stages.items():
        if stage.kind not in kinds or key not in done:
            continue
        meta = store.read_meta(stage)
        if is_pruned(meta):
            continue
        if not all(u in done for u in users.get(key, [])):
            out.kept += 1
            continue
        if dry_run:
            freed = (store.stage_dir(stage) / "artifact.pkl").stat().st_size
        else:
            freed = store.prune(stage)
        out.stages += 1
        out.bytes += freed
    return out
