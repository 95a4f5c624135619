"""SCIM's one-factory presets against the public supply-chain simulator, side by side.

For each preset (1f2s, 1f3s, 1f10s) at the public order-up-to levels, the public S-type
rule's episode reward over ``EPISODES`` episodes of fixed seeds: on this project's env
(``SCIM(instance=..., dynamics="public")`` with :class:`tasks.scim.stype.PublicOrderUpTo`)
and, given ``--public PATH`` (a checkout or extract of
DanieleGammelli/graph-rl-for-network-optimization, the folder that holds ``supplychain/``),
on the public env configured as its ``supplychain/main_<preset>.py`` does (its network
parameters and S-type levels are read from that file) and driven by its own
``s_type_policy``, episode by episode as its test loop does. Without ``--public`` the
public side's figures are read from ``public.csv`` beside this script, which a run with
``--public`` writes (CI has no network). Writes ``README.md`` beside this script.

Usage, from the repository root::

    python reports/reference/scim-public/compare.py            # public side from public.csv
    python reports/reference/scim-public/compare.py --public /tmp/public --commit HASH

Nothing of the public code is copied here: it is imported from PATH at run time.
"""

from __future__ import annotations

import argparse
import ast
import csv
import subprocess
import sys
from pathlib import Path

import numpy as np

from bench import rollout
from tasks.scim import SCIM
from tasks.scim.instance import PUBLIC, PUBLIC_ORDER_UP_TO
from tasks.scim.stype import PublicOrderUpTo

HERE = Path(__file__).resolve().parent
PRESETS = ("1f2s", "1f3s", "1f10s")
EPISODES = 200
"""Episodes per preset and side."""
OUR_SEEDS = tuple(range(EPISODES))
"""``env.reset(seed=...)`` of this project's episodes."""
PUBLIC_SEEDS = tuple(range(EPISODES))
"""``np.random.seed(...)`` before each public ``env.reset()`` (the public env draws its
demand from numpy's global generator; a different generator from ours, so the two sides'
episodes are independent although the numbers are the same)."""
OURS = {  # variant: (dynamics, check)
    "public": ("public", "public"),
    "paper-episode": ("paper", "public"),
    "exact-check": ("public", "exact"),
    "task-default": ("paper", "exact"),
}
"""This project's variants: ``public`` is the comparison; the others are the ablations of
the two choices (the episode's end, the rule's availability test)."""
PUBLIC_VARIANTS = ("as-is", "capped")
"""The public rule as it is, and with its shipments cut to what this project's env
accepts (none below zero, their sum at most the factory's stock), on the public env."""
NETWORK_NAMES = ("edge_list", "dmax", "dvar", "tf", "factory_nodes", "warehouse_nodes",
                 "production_time", "product_prices", "production_costs",
                 "storage_capacities", "storage_costs", "edge_costs", "edge_time")
EDGE_CAPACITY = 1000
"""``G.edges[e]['capacity']`` in every public main script (only its asserts read it)."""
BEFORE = {  # preset: (mean, std, n) of the S-type rule here before this comparison's fixes
    "1f2s": (-3806.5, 233.2, 200),
    "1f3s": (-6004.8, 273.0, 200),
    "1f10s": (-15020.5, 476.0, 200),
}
"""Measured at commit cbec147 (``SCIM.order_up_to_levels`` then: cheapest edge first,
projected to the stores' and the factory's room; 30-step episodes; seeds 0..199)."""
STORE_GRID = tuple(range(8, 26, 2))
"""Shared store levels of the level check (at the public factory level)."""
GRID_EPISODES = 50


# -- this project's side -------------------------------------------------------------------
def ours(name: str, variant: str = "public", seeds=OUR_SEEDS,
         store: float | None = None) -> np.ndarray:
    """Episode rewards of the public rule on this project's env."""
    dynamics, check = OURS[variant]
    level, factory = PUBLIC_ORDER_UP_TO[name]
    task = SCIM(instance=name, dynamics=dynamics)
    policy = PublicOrderUpTo(task, level if store is None else store, factory, check)
    return np.array([rollout(task.make_env(s), policy, seed=s).total_reward for s in seeds])


# -- the public side -----------------------------------------------------------------------
def _evaluate(node: ast.AST, names: dict) -> object:
    code = compile(ast.Expression(node), "<public main>", "eval")
    return eval(code, {"__builtins__": {"range": range, "list": list}}, dict(names))  # noqa: S307


def public_config(path: Path, name: str) -> tuple[dict, dict, tuple[float, float]]:
    """(network parameters, the keywords of its ``Network(...)`` call without ``G``,
    (s_store, s_factory) defaults) as ``supplychain/main_<name>.py`` sets them."""
    tree = ast.parse((path / "supplychain" / f"main_{name}.py").read_text())
    values: dict = {}
    levels: dict = {}
    call = None
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and \
                isinstance(node.targets[0], ast.Name) and node.targets[0].id in NETWORK_NAMES:
            values[node.targets[0].id] = _evaluate(node.value, {})
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "add_argument":
            flag = node.args[0].value if node.args else None
            if flag in ("--s_store", "--s_factory"):
                default = next(k.value for k in node.keywords if k.arg == "default")
                levels[flag] = _evaluate(default, {})
        elif isinstance(node, ast.Call) and getattr(node.func, "id", None) == "Network":
            call = node
    if call is None or set(values) != set(NETWORK_NAMES) or len(levels) != 2:
        raise ValueError(f"{name}: main_{name}.py does not read as expected")
    keywords = {k.arg: _evaluate(k.value, values) for k in call.keywords if k.arg != "G"}
    return values, keywords, (levels["--s_store"], levels["--s_factory"])


def check_config(name: str, values: dict, levels: tuple[float, float]) -> None:
    """Refuse a public configuration that is not this project's preset."""
    dmax, capacity, storage, transport = PUBLIC[name]
    ours_ = {"dmax": dmax, "storage_capacities": capacity, "storage_costs": storage,
             "edge_costs": transport, "dvar": [2] * len(dmax), "tf": 30,
             "product_prices": [15], "production_costs": [5], "edge_time": [1] * len(dmax)}
    wrong = {k: (values[k], v) for k, v in ours_.items() if list(np.ravel(values[k])) !=
             list(np.ravel(v))}
    if tuple(levels) != PUBLIC_ORDER_UP_TO[name]:
        wrong["levels"] = (levels, PUBLIC_ORDER_UP_TO[name])
    if wrong:
        raise ValueError(f"{name}: the public configuration differs (public, ours): {wrong}")


def capped(env, ship: dict, s_factory: float) -> tuple[dict, dict]:
    """The public rule's shipments cut to what this project's env accepts (none below
    zero, their sum at most the factory's stock), and its order for them."""
    ship = {e: max(v, 0.0) for e, v in ship.items()}
    have = env.acc[env.time - 1][0] + env.arrival_prod[env.time][0]
    total = sum(ship.values())
    if total > have:
        ship = {e: v * have / total for e, v in ship.items()}
    left = have - sum(ship.values())
    return {0: min(max(0.0, s_factory - left), env.scenario.storage_capacities[0])}, ship


def public(path: Path, name: str, variant: str = "as-is", seeds=PUBLIC_SEEDS,
           store: float | None = None) -> np.ndarray:
    """Episode rewards of the public rule on the public env."""
    sys.path.insert(0, str(path / "supplychain"))
    try:
        import networkx as nx
        from src.algos.stype_policy import s_type_policy
        from src.envs.scim_env import Network, SupplyChainIventoryManagement
    finally:
        sys.path.pop(0)
    values, keywords, levels = public_config(path, name)
    check_config(name, values, levels)
    s_store, s_factory = levels
    if store is not None:
        s_store = store
    G = nx.DiGraph()
    G.add_edges_from(values["edge_list"])
    for e in G.edges:
        G.edges[e]["capacity"] = EDGE_CAPACITY
    env = SupplyChainIventoryManagement(Network(G=G, **keywords))
    out = []
    for seed in seeds:
        np.random.seed(seed)
        env.reset()
        done, total = False, 0.0
        while not done:
            prod, ship = s_type_policy(env, s_store, s_factory)
            if variant == "capped":
                prod, ship = capped(env, ship, s_factory)
            _, reward, done, _ = env.step((prod, ship))
            total += reward
        out.append(float(total))
    return np.array(out)


def write_public_csv(path: Path, commit: str) -> None:
    """Run the public side (every variant and the level grid) into ``public.csv``."""
    with open(HERE / "public.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["preset", "variant", "store_level", "factory_level", "seed", "reward",
                    "commit"])
        for name in PRESETS:
            store, factory = PUBLIC_ORDER_UP_TO[name]
            for variant in PUBLIC_VARIANTS:
                for seed, r in zip(PUBLIC_SEEDS, public(path, name, variant), strict=True):
                    w.writerow([name, variant, store, factory, seed, f"{r:.6f}", commit])
            for level in STORE_GRID:
                for seed, r in zip(PUBLIC_SEEDS[:GRID_EPISODES],
                                   public(path, name, "as-is",
                                          PUBLIC_SEEDS[:GRID_EPISODES], level),
                                   strict=True):
                    w.writerow([name, f"grid-{level}", level, factory, seed, f"{r:.6f}",
                                commit])


def read_public_csv() -> tuple[dict[tuple[str, str], np.ndarray], str]:
    """{(preset, variant): rewards}, the public commit."""
    rows: dict[tuple[str, str], list[float]] = {}
    commits = set()
    with open(HERE / "public.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            rows.setdefault((row["preset"], row["variant"]), []).append(float(row["reward"]))
            commits.add(row["commit"])
    if len(commits) != 1:
        raise ValueError(f"public.csv: one commit expected, found {sorted(commits)}")
    return {k: np.array(v) for k, v in rows.items()}, commits.pop()


# -- the comparison ------------------------------------------------------------------------
def compare(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """a (ours) against b (public): the difference of the means in standard errors of the
    difference (z) and of b's mean, and the ratio of the spreads (sample std)."""
    se_a, se_b = a.std(ddof=1) / np.sqrt(a.size), b.std(ddof=1) / np.sqrt(b.size)
    diff = a.mean() - b.mean()
    return {"diff": float(diff), "z": float(diff / np.hypot(se_a, se_b)),
            "z_public": float(diff / se_b), "spread": float(a.std(ddof=1) / b.std(ddof=1))}


def holds(c: dict[str, float]) -> bool:
    """The target: within 2 standard errors (of the difference) and the spread within 25%."""
    return abs(c["z"]) <= 2.0 and abs(c["spread"] - 1.0) <= 0.25


def fmt(x: np.ndarray) -> str:
    """mean ± std (n)."""
    return f"{x.mean():.1f} ± {x.std(ddof=1):.1f} ({x.size})"


def readme(pub: dict, commit: str, mine: dict) -> str:
    """The README's text from the public figures and ours."""
    lines = [
        "# SCIM one-factory presets against the public simulator",
        "",
        "Written by `python reports/reference/scim-public/compare.py` (public side from "
        "`public.csv`); `public.csv` by",
        "",
        "```",
        "M=/path/to/mirror/of/DanieleGammelli/graph-rl-for-network-optimization",
        "mkdir -p /tmp/public && git -C $M archive HEAD supplychain | tar -x -C /tmp/public",
        "python reports/reference/scim-public/compare.py --public /tmp/public "
        "--commit $(git -C $M rev-parse HEAD)",
        "```",
        "",
        f"Public simulator: `supplychain/src/envs/scim_env.py` of "
        f"DanieleGammelli/graph-rl-for-network-optimization at commit `{commit}`, configured "
        "by its `supplychain/main_<preset>.py` (read by the script), driven by its "
        "`s_type_policy` at the main scripts' default levels, one episode per seed "
        f"(`np.random.seed(seed)`, seeds 0..{EPISODES - 1}) as its test loop runs them "
        "(until `done`: 31 steps). Ours: `SCIM(instance=<preset>, dynamics=\"public\")` with "
        f"`tasks.scim.stype.PublicOrderUpTo` (check `public`), seeds 0..{EPISODES - 1}. "
        "Rewards are episode sums; ± is the sample standard deviation over episodes. z: the "
        "difference of the means over the standard error of the difference; z (public "
        "SE): over the public mean's standard error alone. Target: |z| <= 2 and the "
        "spread ratio (ours / public) within 0.75..1.25.",
        "",
        "| preset | levels (store, factory) | ours | public | z | z (public SE) | "
        "spread ratio | target |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in PRESETS:
        a, b = mine[(name, "public")], pub[(name, "as-is")]
        c = compare(a, b)
        lines.append(f"| {name} | {PUBLIC_ORDER_UP_TO[name]} | {fmt(a)} | {fmt(b)} | "
                     f"{c['z']:+.2f} | {c['z_public']:+.2f} | {c['spread']:.2f} | "
                     f"{'holds' if holds(c) else 'fails'} |")
    lines += [
        "",
        "## Before the fixes",
        "",
        "The same rule here before (commit cbec147: `SCIM.order_up_to_levels` shipped along "
        "the cheapest edges first and projected shipments and orders to the stores' and "
        "the factory's room, in 30-step episodes) against the same public figures:",
        "",
        "| preset | ours before | public | difference | z | spread ratio |",
        "|---|---|---|---|---|---|",
    ]
    for name in PRESETS:
        mean, std, n = BEFORE[name]
        b = pub[(name, "as-is")]
        se = np.hypot(std / np.sqrt(n), b.std(ddof=1) / np.sqrt(b.size))
        lines.append(f"| {name} | {mean:.1f} ± {std:.1f} ({n}) | {fmt(b)} | "
                     f"{100 * (mean - b.mean()) / abs(b.mean()):+.1f} % | "
                     f"{(mean - b.mean()) / se:+.1f} | {std / b.std(ddof=1):.2f} |")
    lines += [
        "",
        "## Ablations",
        "",
        "Each choice this project could make differently, against the public simulator as "
        "it is (ours: this project's env; public capped: the public env with the public "
        "rule's shipments cut to what this project's env accepts):",
        "",
        "| preset | variant | dynamics | check | reward | difference to public | z | "
        "spread ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in PRESETS:
        b = pub[(name, "as-is")]
        for variant, (dynamics, check) in OURS.items():
            a = mine[(name, variant)]
            c = compare(a, b)
            lines.append(f"| {name} | ours {variant} | {dynamics} | {check} | {fmt(a)} | "
                         f"{c['diff']:+.1f} | {c['z']:+.2f} | {c['spread']:.2f} |")
        a = pub[(name, "capped")]
        c = compare(a, b)
        lines.append(f"| {name} | public capped | public | public | {fmt(a)} | "
                     f"{c['diff']:+.1f} | {c['z']:+.2f} | {c['spread']:.2f} |")
    lines += [
        "",
        f"## The best shared store level ({GRID_EPISODES} episodes, the public factory "
        "level)",
        "",
        "| preset | public main's store level | best here | best on the public simulator | "
        + " | ".join(str(s) for s in STORE_GRID) + " |",
        "|---|---|---|---|" + "---|" * len(STORE_GRID),
    ]
    for name in PRESETS:
        here = {s: mine[(name, f"grid-{s}")].mean() for s in STORE_GRID}
        there = {s: pub[(name, f"grid-{s}")].mean() for s in STORE_GRID}
        cells = " | ".join(f"{here[s]:.0f} / {there[s]:.0f}" for s in STORE_GRID)
        lines.append(f"| {name} | {PUBLIC_ORDER_UP_TO[name][0]} | {max(here, key=here.get)} "
                     f"| {max(there, key=there.get)} | {cells} |")
    lines += ["", "(cells: mean reward here / on the public simulator)", ""]
    lines += findings(pub, mine)
    return "\n".join(lines) + "\n"


def findings(pub: dict, mine: dict) -> list[str]:
    """What differed and what changed, with the ablations' sizes from the figures."""
    def cost(variant: str) -> str:
        return ", ".join(f"{mine[(n, variant)].mean() - mine[(n, 'public')].mean():+.0f} "
                         f"on {n}" for n in PRESETS)

    capped = ", ".join(f"{pub[(n, 'capped')].mean() - pub[(n, 'as-is')].mean():+.1f} on {n}"
                       for n in PRESETS)
    before = ", ".join(f"{BEFORE[n][1] / pub[(n, 'as-is')].std(ddof=1):.2f} on {n}"
                       for n in PRESETS)
    row1 = ("| scim | episode end (`dynamics`) | 31 steps, the last without demand | "
            "`paper`: 30 steps | the paper's text: \"a maximum episode length of 30 "
            f"steps\" | `dynamics: public` (30 steps: {cost('paper-episode')}) |")
    row2 = ("| scim | public S-type shipments | more than the factory's stock when the stale "
            "test passes; negative to a store above its level | at most the stock; none "
            f"below 0 | the env refuses both | `public capped` ({capped}) |")
    text = f"""## What differed, and what changed

The public env and this project's backlog dynamics agree step by step: fed the same
demand table and the same actions, every step's reward is the same to 1e-12 (stock after
demand and shipments, storage on the units on hand, the penalty per unit of backlog and
per unit above capacity with those units discarded, revenue on demand, one-step edges and
production, no stock at the start; the demand noise is U{{0, 1, 2}} on both sides, rounded
half to even). What differed was the episode's end and the S-type rule (line numbers of
the public commit above):

1. **The episode's end.** The public test loop runs until `done`, which `step` sets once
   `t >= tf` (`src/envs/scim_env.py`, lines 205-206), so an episode has 31 steps,
   t = 0..30; its demand table has `tf` = 30 rows and reads 0 at t = 30
   (`get_random_demand`, lines 70-76, a `defaultdict(int)`). The last step sells nothing
   and still charges the orders, shipments, storage and overflow. The paper's text says
   "a maximum episode length of 30 steps", so the task keeps 30 steps by default
   (`dynamics: paper`) and `dynamics: public` runs the public episode; the 30-step
   episode changes the reward by {cost("paper-episode")} (`paper-episode`).
2. **Rationing when the factory is short.** The public rule shares the factory's stock
   over the stores in proportion to their desires (`src/algos/stype_policy.py`, lines
   19-21); ours served the cheapest edge first. Now proportional.
3. **No cut to the room.** The public rule ships each store's whole desire and orders up
   to the factory level, at most the factory's capacity (lines 12, 16, 27-32); ours
   projected both to the stores' room (capacity plus the next step's mean demand) and the
   factory's room. Now uncut: the units above a capacity are discarded at the penalty, as
   the public env does.
4. **The public rule's availability test.** It ships the desires in full when
   `acc[t-1][0] + arrival_prod[t-1][0]` covers them (line 15): the factory's stock before
   the production that lands now plus the production ordered two steps ago, while the
   shares and the order use `arrival_prod[t][0]`, the production that lands now (lines
   21, 27). `PublicOrderUpTo` (check `public`) reproduces it from its own last two orders;
   `exact` tests the stock now: {cost("exact-check")} (`exact-check`; 1f10s's factory is
   never short).

Kept different on purpose, both measured on the public env (`public capped`:
{capped}): the public rule may ship more than the factory holds when its test passes on a
stale stock (the factory's stock then goes negative at the penalty; this project's env
refuses such an action), and it ships a negative amount (a return at a negative transport
cost) to a store above its level (this project's env refuses negative shipments). The rule
here ships at most the stock and nothing to a store above its level.

The spread over episodes was already close before the fixes ({before}, ours / public):
the issue's "about twice on 1f2s" is not reproduced with these seeds.

## Departures (for the task's table)

| task | parameter | public code | ours | why | ablation |
|---|---|---|---|---|---|
{row1}
{row2}
"""
    return text.splitlines()


def main(argv: list[str] | None = None) -> None:
    """Run the public side when asked, then ours, and write the README."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--public", type=Path, help="folder holding the public supplychain/")
    ap.add_argument("--commit", help="the public commit (default: git rev-parse HEAD in "
                                     "--public)")
    args = ap.parse_args(argv)
    if args.public is not None:
        commit = args.commit or subprocess.run(
            ["git", "-C", str(args.public), "rev-parse", "HEAD"], capture_output=True,
            text=True, check=True).stdout.strip()
        write_public_csv(args.public, commit)
    pub, commit = read_public_csv()
    mine = {(name, v): ours(name, v) for name in PRESETS for v in OURS}
    for name in PRESETS:
        for level in STORE_GRID:
            mine[(name, f"grid-{level}")] = ours(name, "public", OUR_SEEDS[:GRID_EPISODES],
                                                 level)
    (HERE / "README.md").write_text(readme(pub, commit, mine))
    for name in PRESETS:
        c = compare(mine[(name, "public")], pub[(name, "as-is")])
        print(f"{name}: z {c['z']:+.2f}, spread ratio {c['spread']:.2f}, "
              f"{'holds' if holds(c) else 'fails'}")


if __name__ == "__main__":
    main()
