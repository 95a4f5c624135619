"""The exact inverse problem on SCIP: z continuous in [0, 1], spatial branch and bound.

Variables theta, nu, z, lambda, w, tau and eps with finite boxes (the bilinear terms need
them), a_kt = theta_k'u_t - nu_k as an auxiliary so that each gap holds one bilinear term
per piece, and an epigraph variable for the quadratic objective (SCIP's objective must be
linear). A warm start (theta, nu) from the alternating heuristic enters as a full solution
(the rest solved for with theta and nu fixed), in place of SCIP's sub-NLP heuristic (a local
solve of the same problem). The result reports SCIP's proven lower bound and gap.
"""

from __future__ import annotations

import time

import numpy as np
from pyscipopt import SCIP_EVENTTYPE, Eventhdlr, Model, quicksum

from methods.structured.inverse import alternating
from methods.structured.inverse.alternating import gaps_given_theta
from methods.structured.inverse.model import Bounds, InverseResult, loss_of
from methods.structured.inverse.registry import FitOptions
from methods.structured.terms import DemoTerms, learns_weight

SENTINEL = 1e19
"""SCIP's infinity is 1e20: a bound or gap beyond this is 'none known'."""
OPTIMAL_REL_GAP = 1e-4
"""SCIP stops at this relative gap (or its absolute gap limit): status ``gap_limit``, with
both gaps reported; ``optimal`` is SCIP's own status only."""
STATUS = {"optimal": "optimal", "timelimit": "time_limit", "gaplimit": "gap_limit",
          "nodelimit": "node_limit", "totalnodelimit": "node_limit",
          "lpiterlimit": "node_limit", "userinterrupt": "time_limit"}


class _SimplexBudget(Eventhdlr):
    """Interrupts SCIP once its simplex iterations reach ``budget``: a work limit that, unlike
    a time limit, stops at the same point on any load. Checked after every LP solve and every
    cut that enters the LP (a node's cut loop can resolve its LP hundreds of times)."""

    EVENTS = SCIP_EVENTTYPE.LPEVENT | SCIP_EVENTTYPE.ROWADDEDLP

    def __init__(self, budget: int) -> None:
        self.budget, self.hit = int(budget), False

    def eventinit(self) -> None:
        self.model.catchEvent(self.EVENTS, self)

    def eventexit(self) -> None:
        self.model.dropEvent(self.EVENTS, self)

    def eventexec(self, event) -> None:
        if not self.hit and self.model.getNLPIterations() >= self.budget:
            self.hit = True
            self.model.interruptSolve()


def _model(terms: list[DemoTerms], K: int, rho: float, bounds: Bounds,
           node_limit: int | None, time_limit: float | None,
           obbt: bool) -> tuple[Model, list, list, list | None]:
    """The inverse problem on SCIP, deterministic on one thread; returns the model and its
    theta (K x m), nu (K) and learned tracking weights (None: the task's)."""
    m, T = terms[0].m, len(terms)
    model = Model("inverse-fop")
    model.hideOutput()
    model.setParam("parallel/maxnthreads", 1)
    model.setParam("randomization/randomseedshift", 0)
    if node_limit is not None:
        model.setParam("limits/totalnodes", int(node_limit))
    if time_limit is not None:
        model.setParam("limits/time", float(time_limit))
    if not obbt:
        model.setParam("propagating/obbt/freq", -1)
    theta = [[model.addVar(f"theta_{k}_{j}", lb=-bounds.theta, ub=bounds.theta)
              for j in range(m)] for k in range(K)]
    nu = [model.addVar(f"nu_{k}", lb=-bounds.nu, ub=bounds.nu) for k in range(K)]
    z = [[model.addVar(f"z_{t}_{k}", lb=0.0, ub=1.0) for k in range(K)] for t in range(T)]
    eps = [model.addVar(f"eps_{t}", lb=0.0) for t in range(T)]
    learned = learns_weight(terms)
    omega0 = terms[0].weight
    omega = ([model.addVar(f"omega_{i}", lb=0.0, ub=bounds.omega) for i in range(omega0.size)]
             if learned else None)
    for t, d in enumerate(terms):
        amax = bounds.theta * float(np.abs(d.u).sum()) + bounds.nu
        a = [model.addVar(f"a_{t}_{k}", lb=-amax, ub=amax) for k in range(K)]
        tau = [model.addVar(f"tau_{t}_{k}", lb=0.0, ub=amax) for k in range(K)]
        for k in range(K):
            model.addCons(a[k] == quicksum(float(d.u[j]) * theta[k][j] for j in range(m)
                                           if d.u[j] != 0) - nu[k])
            model.addCons(tau[k] >= a[k])
        G = d.G.tocsc()
        E = d.E.tocsc()
        lam = [model.addVar(f"lam_{t}_{i}", lb=0.0, ub=bounds.lam) for i in range(G.shape[0])]
        w = [model.addVar(f"w_{t}_{i}", lb=-bounds.w, ub=bounds.w) for i in range(E.shape[0])]
        tracking_gap, mu, Mc = [], [], None
        if d.M is not None:  # L1 tracking: |mu_i| <= omega_i, gap omega'|r| - mu'r
            Mc = d.M.tocsc()
            box = bounds.omega if learned else float(d.weight.max(initial=0.0))
            mu = [model.addVar(f"mu_{t}_{i}", lb=-box, ub=box) for i in range(Mc.shape[0])]
            for i in range(Mc.shape[0]):
                bound = omega[i] if learned else float(d.weight[i])
                model.addCons(mu[i] <= bound)
                model.addCons(-mu[i] <= bound)
                ri = float(d.r[i])
                tracking_gap.append(abs(ri) * (omega[i] if learned else float(d.weight[i]))
                                    - ri * mu[i])
        for jj, j in enumerate(d.free):  # stationarity of the free variables
            lin = [float(v) * lam[i] for i, v in zip(G.indices[G.indptr[jj]:G.indptr[jj + 1]],
                                                     G.data[G.indptr[jj]:G.indptr[jj + 1]],
                                                     strict=True)]
            lin += [float(v) * w[i] for i, v in zip(E.indices[E.indptr[jj]:E.indptr[jj + 1]],
                                                    E.data[E.indptr[jj]:E.indptr[jj + 1]],
                                                    strict=True)]
            if Mc is not None:
                lin += [float(v) * mu[i] for i, v in zip(
                    Mc.indices[Mc.indptr[jj]:Mc.indptr[jj + 1]],
                    Mc.data[Mc.indptr[jj]:Mc.indptr[jj + 1]], strict=True)]
            if d.D is not None and learned:  # squared tracking: d g / d omega
                lin += [float(d.D[jj, i]) * (omega[i] - float(omega0[i]))
                        for i in np.flatnonzero(d.D[jj])]
            model.addCons(float(d.g[jj]) + quicksum(lin)
                          + quicksum(z[t][k] * theta[k][j] for k in range(K)) == 0)
        model.addCons(eps[t] == quicksum(tau) - quicksum(z[t][k] * a[k] for k in range(K))
                      + quicksum(float(s) * lam[i] for i, s in enumerate(d.s) if s != 0)
                      + quicksum(tracking_gap))
    objective = model.addVar("objective", lb=0.0)
    ridge = quicksum(v * v for row in theta for v in row)
    if learned:
        ridge = ridge + quicksum((o - float(o0)) * (o - float(o0))
                                 for o, o0 in zip(omega, omega0, strict=True))
    model.addCons(objective >= quicksum(e * e for e in eps) + rho * ridge)
    model.setObjective(objective, "minimize")
    return model, theta, nu, omega


def _given(theta: list, nu: list, omega: list | None,
           start: InverseResult) -> list[tuple[object, float]]:
    """(variable, value) of what the warm start gives: theta, nu and learned weights."""
    given = [(v, float(x)) for row, xs in zip(theta, start.theta, strict=True)
             for v, x in zip(row, xs, strict=True)]
    given += [(v, float(x)) for v, x in zip(nu, start.nu, strict=True)]
    if omega is not None and start.weight is not None:
        given += [(v, float(x)) for v, x in zip(omega, start.weight, strict=True)]
    return given


def _full_start(terms: list[DemoTerms], K: int, rho: float, bounds: Bounds,
                start: InverseResult, time_limit: float | None) -> dict[str, float] | None:
    """Every variable's value at the warm start: the same model with (theta, nu, omega)
    fixed, where the bilinear terms turn linear, solved for the rest (z, lambda, w, ...)
    inside SCIP's boxes. None when the warm start has no point inside them or that solve
    fails (SCIP's LP solver can, on near-fixed boxes)."""
    model, theta, nu, omega = _model(terms, K, rho, bounds, None, time_limit, obbt=False)
    for v, x in _given(theta, nu, omega, start):
        x = min(max(x, v.getLbOriginal()), v.getUbOriginal())
        model.chgVarLb(v, x)
        model.chgVarUb(v, x)
    try:
        model.optimize()
    except Exception:  # pyscipopt raises a bare Exception on SCIP's error codes
        return None
    if model.getNSols() == 0:
        return None
    best = model.getBestSol()
    return {v.name: model.getSolVal(best, v) for v in model.getVars()}


def solve_scip(terms: list[DemoTerms], K: int, rho: float, bounds: Bounds,
               time_limit: float | None = None, start: InverseResult | None = None,
               gap_limit: float = 1e-6, node_limit: int | None = 100_000,
               obbt: bool = True, lp_iterations: int | None = None) -> InverseResult:
    """Solve the duality-gap inverse problem to proven optimality or the budget.

    The budget is ``node_limit`` nodes and, where given, ``lp_iterations`` simplex
    iterations in all (SCIP is deterministic on one thread, so the same data gives the same
    result on any load; either ends as status ``node_limit``); ``time_limit`` is a safety cap
    whose hit is reported (``time_capped``). ``obbt`` False turns off optimization-based
    bound tightening.
    """
    t0 = time.perf_counter()
    m, T = terms[0].m, len(terms)
    model, theta, nu, omega = _model(terms, K, rho, bounds, node_limit, time_limit, obbt)
    work = None
    if lp_iterations is not None:
        work = _SimplexBudget(lp_iterations)
        model.includeEventhdlr(work, "simplex-budget", "stops at a simplex iteration budget")
    model.setParam("limits/absgap", gap_limit)
    model.setParam("limits/gap", OPTIMAL_REL_GAP)
    learned = omega is not None
    omega0 = terms[0].weight
    if start is not None and start.ok:
        # the warm start is a local solution of this same nonconvex problem, which is what
        # the sub-NLP heuristic (Ipopt from the LP solution) would search for: on 20 AV demos
        # its one solve at the root ran past 400 s while the root LP took 0.8 s. It enters
        # whole: SCIP's completion of a partial one (a sub-SCIP in presolve) held 5 AV demos
        # past 400 s
        model.setParam("heuristics/subnlp/freq", -1)
        values = _full_start(terms, K, rho, bounds, start, time_limit)
        if values is None:  # then a partial one (theta, nu, omega) for SCIP to complete
            values = {v.name: x for v, x in _given(theta, nu, omega, start)}
            sol = model.createPartialSol()
        else:
            sol = model.createSol()
        for v in model.getVars():
            if v.name in values:
                model.setSolVal(sol, v, values[v.name])
        model.addSol(sol)  # checked (or completed) when SCIP transforms the problem
        if time_limit is not None:  # the cap covers both solves
            model.setParam("limits/time", max(time_limit - (time.perf_counter() - t0), 1e-3))
    model.optimize()
    status = model.getStatus()
    if work is not None and work.hit and status == "userinterrupt":
        status = "lpiterlimit"  # the deterministic budget, not the wall clock
    if model.getNSols() == 0:  # the proven bound still holds, and a cap still happened
        dual = model.getDualbound()
        return InverseResult(theta=np.zeros((K, m)), nu=np.zeros(K), gaps=np.full(T, np.nan),
                             loss=float("nan"), solver="scip", status="failed",
                             solve_time_s=time.perf_counter() - t0,
                             time_capped=status == "timelimit",
                             lower_bound=float(dual) if abs(dual) < SENTINEL else float("nan"),
                             message=f"SCIP found no solution (status {status}, "
                                     f"{model.getNNodes()} nodes, "
                                     f"{model.getNLPIterations()} simplex iterations)")
    best = model.getBestSol()
    th = np.array([[model.getSolVal(best, v) for v in row] for row in theta])
    nv = np.array([model.getSolVal(best, v) for v in nu])
    primal, dual, rel = model.getPrimalbound(), model.getDualbound(), model.getGap()
    dual = float(dual) if abs(dual) < SENTINEL else float("nan")  # no raw +-1e20 sentinels
    rel = float(rel) if abs(rel) < SENTINEL else float("nan")
    # the per-demo gaps of the returned terms, recomputed (SCIP's own eps values carry its
    # feasibility tolerances)
    om = (np.maximum([model.getSolVal(best, o) for o in omega], 0.0) if learned else None)
    gaps, zz = gaps_given_theta(terms, th, nv, bounds, om)
    loss = loss_of(gaps, th, rho, None if om is None else om - omega0)
    abs_gap = max(loss - dual, 0.0) if np.isfinite(dual) else float("nan")
    label = STATUS.get(status, "feasible")  # SCIP's own word, with both gaps beside it
    return InverseResult(
        theta=th, nu=nv, gaps=gaps, loss=loss, solver="scip", status=label,
        solve_time_s=time.perf_counter() - t0, time_capped=status == "timelimit",
        lower_bound=dual, optimality_gap=float(abs_gap), relative_gap=rel, z=zz, weight=om,
        message=f"SCIP status {status}, {model.getNNodes()} nodes, "
                f"{model.getNLPIterations()} simplex iterations, relative gap "
                f"{rel:.3g}, absolute gap {abs_gap:.3g} (primal {primal:.6g})",
    )


def solve(terms: list[DemoTerms], K: int, rho: float, bounds: Bounds,
          options: FitOptions) -> InverseResult:
    """The registry's entry: SCIP, warm-started by the alternating heuristic unless
    ``options.warm_start`` is False. Where SCIP finds nothing, or nothing as good, within its
    budget, the warm start is returned with SCIP's lower bound (which still holds)."""
    t0 = time.perf_counter()
    start = None
    if options.warm_start:
        start = alternating.solve(terms, K, rho, bounds, options)
    remaining = None
    if options.time_limit is not None:
        remaining = max(1.0, options.time_limit - (time.perf_counter() - t0))
    result = solve_scip(terms, K, rho, bounds, time_limit=remaining, start=start,
                        node_limit=options.node_limit, obbt=options.scip_obbt,
                        lp_iterations=options.lp_iterations)
    result.time_capped = result.time_capped or bool(start is not None and start.time_capped)
    if start is None or not start.ok or (result.ok and result.loss <= start.loss):
        return result
    why = "found no solution" if not result.ok else (
        f"returned loss {result.loss:.6g}, worse than its warm start's")
    start.message = (f"SCIP {why} ({result.message}); the alternating warm start is "
                     f"returned ({start.message})")
    start.lower_bound = result.lower_bound
    start.optimality_gap = (max(start.loss - result.lower_bound, 0.0)
                            if np.isfinite(result.lower_bound) else float("nan"))
    start.time_capped = result.time_capped
    if result.ok:  # a point at least as good as SCIP's: SCIP's proof covers it
        start.status = result.status
        start.relative_gap = result.relative_gap
    start.solver = "scip"
    return start
