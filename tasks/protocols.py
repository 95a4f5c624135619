"""What a task can offer the methods, as typed contracts a task declares by inheritance.

A task lists the protocols it implements among its bases, ``class AV(Task, Expert,
StructuredTask, GraphTask, ...)``; a method lists the ones it needs (``Method.requires``,
or per task ``Method.requirements``). The harness matches the two by declaration, never by
member names (:func:`bench.core.contracts.pair`): a task that does not declare a required
protocol is skipped with the reason, one that declares it but misses a member (or takes the
wrong arguments) is refused naming the member and its signature. An optional hook (the
demo labels, the symmetries, the subgoal's frame) is used where the task declares it.

This module imports numpy, :mod:`tasks.fop` and :mod:`bench.core.api` only: declaring or
checking a capability loads no solver and no learner. The harness's own protocols
(:class:`bench.core.api.Expert`, :class:`bench.core.api.Policy`) live in :mod:`bench.core.api`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from bench.core.api import Expert
from tasks.fop import FOPData

if TYPE_CHECKING:
    from methods.terminal import TerminalCost

__all__ = [
    "DirectActionTask", "DirectVector", "Expert", "FOPData", "FOPTask", "FeatureTask",
    "GraphTask", "LabelledDemos", "MultiStepTask", "Oracle", "OrderUpToTask",
    "ProjectedAction", "ServeOnlyTask", "StructuredTask", "SubgoalFrame", "SubgoalVector",
    "SymmetricDemos", "TerminalController", "TerminalState", "UpperLevelChoice",
]


# --- the lower level -----------------------------------------------------------------------

class ProjectedAction(Protocol):
    """A feasible action near a proposed one (imitation's decoder, every FOP's fallback)."""

    def project(self, obs: Any, u: np.ndarray) -> np.ndarray:
        """A feasible env action near u (m,): the env refuses infeasible ones."""


class FOPTask(ProjectedAction, Protocol):
    """A one-step convex FOP whose subgoal rows a + B u are the state after the decision
    (what a terminal-cost controller needs)."""

    def fop(self, obs: Any) -> FOPData:
        """The step's FOP (c, B, a, relation, H, b, lb, ub, ...), without learned terms."""


class StructuredTask(FOPTask, Protocol):
    """A task whose decision is the solution of its one-step FOP at the subgoal the upper
    level proposes: m decision variables u, r subgoal rows a + B u (relation) xhat."""

    def subgoal_from_action(self, obs: Any, action: np.ndarray) -> np.ndarray:
        """The upper level's output (its head's sample) -> the subgoal xhat (r,)."""

    def subgoal_of(self, obs: Any, u: np.ndarray) -> np.ndarray:
        """The subgoal (r,) an action u (m,) attains: a + B u in the FOP's rows."""


class LabelledDemos(Protocol):
    """Optional: how a demo step is labelled for the inverse problem."""

    def demo_subgoal(self, obs: Any, u: np.ndarray) -> np.ndarray:
        """The subgoal (r,) a demo step's action u is labelled with (else subgoal_of)."""


class SymmetricDemos(Protocol):
    """Optional: symmetries of the task's problem (``demo_symmetries: true`` uses them)."""

    def demo_symmetries(self, obs: Any, u: np.ndarray) -> list[tuple[Any, np.ndarray]]:
        """Images (obs', u') of a demo step under symmetries of the problem."""


# --- the upper level -----------------------------------------------------------------------

class UpperLevelChoice(Protocol):
    """The upper level a task declares: a key of ``methods.bilevel.protocols.UPPER_LEVELS``
    (an attribute with a default: a task sets ``upper_level`` without declaring this)."""

    upper_level: ClassVar[str] = "a2c-gnn"


class GraphTask(Protocol):
    """The state as a graph, for the A2C-GNN upper level (:mod:`methods.rl.a2c_gnn`)."""

    subgoal_head: ClassVar[str] = "node"
    """The head a bi-level method samples its subgoal from (one of ``HEADS``)."""
    a2c_episodes: ClassVar[dict[str, int]] = {}
    """Per profile, the task's own A2C budget where the paper trains it longer."""

    def graph(self, obs: Any) -> dict[str, np.ndarray]:
        """x (n, d) node features, edge_index (2, m) message-passing edges, pair (n, n, k)
        pair features; optional gaussian (n,) bools: the nodes of the mixed head's
        Gaussian part."""


class FeatureTask(Protocol):
    """The state as a flat vector, for the SAC upper level (:mod:`methods.rl.sac`)."""

    def features(self, obs: Any) -> np.ndarray:
        """The upper level's input at this state: a flat float vector of fixed length."""


class SubgoalVector(Protocol):
    """What a vector upper level (SAC) needs beyond the features: the subgoal's size."""

    def subgoal_dim(self) -> int:
        """d: the SAC action in [-1, 1]^d that subgoal_from_action maps to xhat."""


class SubgoalFrame(Protocol):
    """Optional: the frame the features see the subgoal in (the robot's: its own pose), so
    that a regressor learns a target the features can explain."""

    def subgoal_to_frame(self, obs: Any, s: np.ndarray) -> np.ndarray:
        """The subgoal s in the features' frame at obs."""

    def subgoal_from_frame(self, obs: Any, y: np.ndarray) -> np.ndarray:
        """The inverse: the subgoal whose frame coordinates at obs are y."""


class DirectActionTask(Protocol):
    """What end-to-end RL needs of a task: the upper level's output as the action."""

    direct_head: ClassVar[str] = "options"
    """The A2C-GNN head whose sample direct_action reads (one of its ``HEADS``)."""

    def direct_action(self, obs: Any, action: np.ndarray) -> np.ndarray:
        """The upper level's output -> a feasible env action, without a FOP."""


class DirectVector(Protocol):
    """What a vector upper level (SAC) needs for end-to-end RL: the action's size."""

    def direct_dim(self) -> int:
        """d: the SAC action in [-1, 1]^d that direct_action maps to the env action."""


# --- terminal costs ------------------------------------------------------------------------

class TerminalState(Protocol):
    """Optional: the state a terminal cost sees, an affine map of the subgoal rows."""

    def terminal_state(self, obs: Any) -> tuple[np.ndarray, np.ndarray]:
        """(T (d, r), t0 (d,)): x = T s + t0 for the subgoal rows s = a + B u at obs."""


class MultiStepTask(Protocol):
    """Optional: the lower level over several steps, for a controller of horizon N > 1."""

    def horizon_fop(self, obs: Any, horizon: int) -> tuple[FOPData, tuple]:
        """(The FOP over z = [u_0; ...; u_{N'-1}], N' <= ``horizon`` the steps the episode
        has left, u_0 the decision now and the subgoal rows those of step 0; (B_N, a_N):
        the state after the last step, a_N + B_N z, in the subgoal rows' terms)."""


class TerminalController(Protocol):
    """Optional: the task's own short-horizon controller for a quadratic terminal cost (the
    robot's: the exact unicycle by IPOPT, its obstacles hard), used instead of the FOP."""

    def terminal_controller(self, V: TerminalCost, horizon: int, stability: float,
                            state_map: str, stage_R: np.ndarray | None = None) -> Any:
        """A policy (``act(obs)`` -> a feasible action) minimizing the FOP's stage cost (plus
        l ||u||^2 and u'diag(stage_R)u) over ``horizon`` steps + V of the state after."""


# --- baselines -----------------------------------------------------------------------------

class Oracle(Protocol):
    """Optional: a task whose demos' expert may know less than the oracle (AV's
    ``demo_expert``) names the oracle apart."""

    def oracle(self) -> Any:
        """The expert with everything it may know (a policy: ``act``, ``reset``)."""


class ServeOnlyTask(Protocol):
    """A fleet task that can serve its requests without repositioning."""

    def serve_only(self, obs: Any) -> np.ndarray:
        """The action that serves the most profitable requests the idle vehicles can, with
        no rebalancing flow."""


class OrderUpToTask(Protocol):
    """What the S-type heuristic needs of a task: its order-up-to rule."""

    def order_up_to(self, obs: Any, store_cover: float, warehouse_cover: float) -> np.ndarray:
        """The feasible action that brings stores up to ``store_cover`` and warehouses up
        to ``warehouse_cover`` steps of mean demand."""
