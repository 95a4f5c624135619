"""Profiles scale budgets, not code paths.

A profile sets the harness's settings (evaluation and demo episodes, stage time limits,
retries) and selects each method's ``budgets[profile]``. Precedence, lowest first: these
defaults, the task's ``settings[profile]``, the experiment file's ``settings:``.
"""

from __future__ import annotations

from typing import Any

PROFILES: dict[str, dict[str, Any]] = {
    # CI: seconds per cell.
    "smoke": {"eval_episodes": 2, "demo_episodes": 2, "stage_timeout_s": 900, "retries": 2},
    # The whole table in well under an hour on 2 cores.
    "quick": {"eval_episodes": 5, "demo_episodes": 5, "stage_timeout_s": 3600, "retries": 2},
    # The paper's budgets.
    "paper": {"eval_episodes": 10, "demo_episodes": 10, "stage_timeout_s": 172800, "retries": 3},
}

SETTING_TYPES: dict[str, type] = {
    "eval_episodes": int,
    "demo_episodes": int,
    "stage_timeout_s": float,
    "retries": int,
}


def settings_for(profile: str, task_settings: dict[str, dict[str, Any]] | None = None,
                 overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The effective settings of ``profile`` after the task's and the experiment's."""
    out = dict(PROFILES[profile])
    out.update((task_settings or {}).get(profile, {}))
    out.update(overrides or {})
    return out
