"""Experiment files (YAML) -> validated :class:`Experiment` specs and their grid cells.

Shape::

    name: my-exp
    tasks:   {my-task: {n: 4}}                   # task -> parameters (defaults for the rest)
    methods: {my-method: {}, other-method: {}}   # method -> parameters
    grid:    {seed: [0, 1, 2], demo_noise: [0.0, 0.5]}   # axes over any parameter
    profile: smoke                               # smoke | quick | paper (the default)
    profiles:                                    # optional: what each profile changes,
      quick: {grid: {seed: [0, 1, 2, 3, 4]}}     # merged into the fields above
    reference: my_table                          # optional: a table of the paper's numbers
    report:  {table: [reward], gap_closed: {...}, figures: [{x: demo_noise, y: reward}]}
    settings: {eval_episodes: 3}                 # optional overrides of the profile
    budget: {episodes: 10000, lr: 5.0e-5}        # optional: budget keys for every method
                                                 # of the profile that has them
    plugins: [mypkg.plugins]                     # optional extra plug-in modules

A packaged experiment is named ``<experiment>`` or ``<profile>/<experiment>``
(``quick/av-main``: ``bench/experiments/av-main.yaml`` at profile quick). The profile is the
one given to :func:`load`, else the one the name gives, else the file's ``profile:``, else
smoke; its overlay in ``profiles:`` is merged in (mappings key by key, any other value
replaced) before the ``--set`` overrides.

A grid axis named after a parameter applies to every listed task or method that has it
(a method-only axis such as ``K`` leaves the other methods with one cell); ``plugin.param``
restricts it to one plug-in. Everything is checked before anything runs; a bad file raises
:class:`SpecError` naming the file, the field and the reason.
"""

from __future__ import annotations

from pathlib import Path

from bench.spec.experiment import HARNESS_METRICS, PACKAGED_EXPERIMENTS, Cell, Experiment, SpecError
from bench.spec.specfile import (
    apply_override,
    read_yaml,
    repeated_overrides,
    resolve,
    resolve_path,
    with_profile,
)
from bench.spec.validate import validate

__all__ = ["HARNESS_METRICS", "PACKAGED_EXPERIMENTS", "Cell", "Experiment", "SpecError",
           "apply_override", "load", "read_yaml", "resolve", "resolve_path", "validate",
           "with_profile"]


def load(file: str | Path, profile: str | None = None,
         overrides: list[str] | None = None) -> Experiment:
    """Read and validate an experiment file at one profile (``profile``, else the one
    ``file``'s name gives, else the file's); each ``overrides`` entry ``dotted.key=yaml
    value`` then sets one field of that profile's experiment (e.g.
    ``tasks.<task>.steps=10``)."""
    path, named = resolve(file)
    data = read_yaml(path)
    chosen = profile or named or data.get("profile") or "smoke"
    if isinstance(chosen, str):
        data = with_profile(data, chosen, path)
    if (twice := repeated_overrides(overrides or [])) is not None:
        raise SpecError(path, "--set", f"{twice[0]!r} and {twice[1]!r} set the same field; "
                                       f"give it once")
    for item in overrides or []:
        apply_override(data, item, path)
    if overrides:
        data["overrides"] = [*(data.get("overrides") or []), *overrides]
    return validate(data, path, profile=profile or named)

