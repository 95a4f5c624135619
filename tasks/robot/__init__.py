"""Mobile robot navigation, the paper's third case study.

A unicycle drives from a start to a goal between circular obstacles. The upper level (SAC)
proposes a waypoint and heading relative to the robot (in the frame of the goal's
bearing); the lower level (the paper's robot problem) is the QP

    min_u  c_p ||p_{t+1} - p_hat||^2 + c_h (th_{t+1} - th_hat)^2 + c_u ||u||^2
           + sum_k max(alpha_k'u - beta_k, 0)
    s.t.   p_{t+1} = p_t + Ts v (cos th_t, sin th_t),  th_{t+1} = th_t + Ts w   (linear in u)
           n_j'(p_{t+1} - o_j) >= r_j + d_safe  for every obstacle j near the robot,
           v_min <= v <= v_max,  w_min <= w <= w_max,

where n_j is the unit vector from o_j to p_t: the half-plane is tangent to the inflated
obstacle, a conservative (hence safe) restriction of ||p_{t+1} - o_j|| >= r_j + d_safe.
The subgoal enters as soft tracking, so the inverse problem is not degenerate.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench import Param, Task, Trajectory, task
from bench.core.api import Expert
from tasks.fop import FOPData
from tasks.protocols import (
    DirectActionTask,
    DirectVector,
    FeatureTask,
    StructuredTask,
    SubgoalFrame,
    SubgoalVector,
    SymmetricDemos,
    TerminalController,
    TerminalState,
)
from tasks.robot.env import RobotEnv, split, unicycle
from tasks.robot.layout import FIXED, Layout, random_layout
from tasks.robot.mpc import NMPCExpert

WAYPOINT_REACH = 0.5
"""How far ahead (m) the upper level's waypoint can be."""


@task
class Robot(Task, Expert, StructuredTask, FeatureTask, SubgoalVector, DirectActionTask,
            DirectVector, TerminalState, TerminalController, SymmetricDemos, SubgoalFrame):
    """Unicycle navigation with a nonlinear MPC expert (CasADi + IPOPT)."""

    name = "robot"
    upper_level = "sac"
    regulation = True
    """A regulation task: its cost vanishes at a set point, the goal (value-approx's
    ``decrease`` condition applies)."""
    parameters = {
        "ts": Param(0.1, "sampling time Ts (s)", low=1e-3),
        "v_max": Param(1.0, "largest speed (m/s)", low=1e-3),
        "w_max": Param(2.0, "largest turn rate (rad/s)", low=1e-3),
        "margin": Param(0.1, "safety margin d_safe around the obstacles (m)", low=0.0),
        "goal_radius": Param(0.1, "the goal is reached within this distance (m)", low=1e-3),
        "max_steps": Param(150, "episode limit (steps)", low=1),
        "layout": Param("fixed", "obstacles: the tables' fixed layout, or drawn from the "
                                 "episode seed", choices=("fixed", "random")),
        "c_p": Param(1.0, "FOP: position tracking weight", low=0.0),
        "c_h": Param(5.0, "FOP: heading tracking weight; the FOP turns at "
                          "w = c_h Ts dth / (c_u + c_h Ts^2)", low=0.0),
        "c_u": Param(0.05, "control-effort weight of the reward and of the FOP", low=0.0),
        "sensing": Param(1.5, "FOP: obstacles within this distance are constrained (m)",
                         low=0.0),
        "nonconvex": Param(False, "add the Gaussian repulsive field to the true cost"),
        "field_amplitude": Param(1.0, "repulsive field amplitude A", low=0.0),
        "field_sigma": Param(0.3, "repulsive field range sigma (m)", low=1e-3),
        "mpc_horizon": Param(20, "NMPC horizon (steps)", low=1),
        "expert_cost": Param("tracking", "the NMPC expert's cost: q ||p_k - goal||^2 + "
                                         "expert_r ||u_k||^2 a step and q_N ||p_N - goal||^2 "
                                         "(q = 1, q_N = 5), or minus the reward summed over "
                                         "its horizon (horizon-reward: 10 ||p_N - goal|| + "
                                         "c_u sum ||u||^2, which has no reason to arrive early)",
                             choices=("tracking", "horizon-reward")),
        "expert_r": Param(None, "the expert's control-effort weight (None: the reward's c_u; "
                                "an earlier expert used 0.01 whatever c_u)", type=float,
                          low=0.0),
    }
    test_params = {"max_steps": 12, "mpc_horizon": 8}
    metrics = {"travel_time_s": "lower", "path_length_m": "lower", "energy_j": "lower",
               "success": "higher", "collisions": "lower", "min_clearance_m": "higher",
               "reward": "higher"}
    conditional_metrics = {"path_length_m": "success", "energy_j": "success"}
    flags = {"collisions": (">", 0.0, "collided"), "success": ("<", 1.0, "missed the goal")}

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        p = self.params
        self.field = (p["field_amplitude"], p["field_sigma"]) if p["nonconvex"] else None

    def layout_for(self, seed: int) -> Layout:
        """The fixed layout, or (``layout: random``) one drawn from ``seed``."""
        if self.params["layout"] == "fixed":
            return FIXED
        return random_layout(seed, self.params["margin"])

    def make_env(self, seed: int, layout: Layout | None = None) -> RobotEnv:
        p = self.params
        return RobotEnv(layout or self.layout_for(seed), p["ts"], p["v_max"], p["w_max"],
                        p["c_u"], p["goal_radius"], p["max_steps"], self.field)

    def training_env(self, seed: int) -> RobotEnv:
        """Training episodes see randomized layouts (drawn from the seed)."""
        return self.make_env(seed, random_layout(seed, self.params["margin"]))

    def expert(self) -> NMPCExpert:
        return _ExpertFor(self)

    def episode_metrics(self, trajectory: Trajectory) -> dict[str, float]:
        """travel time = steps until the goal x Ts (the episode limit when the goal is not
        reached, after a collision too);
        path length = sum ||p_{t+1} - p_t||; energy = sum_t (v_t^2 + w_t^2) Ts (J, for unit
        mass and inertia), both of successful episodes only (NaN otherwise, as the paper
        tables them beside the success rate); collisions; success; the smallest clearance
        to an obstacle."""
        ts = self.params["ts"]
        states = np.stack([split(o)[0] for o in trajectory.observations])
        u = np.stack([np.asarray(a, float) for a in trajectory.actions])
        infos = trajectory.infos
        success = any(i["success"] for i in infos)
        return {
            "travel_time_s": (len(trajectory) if success else self.params["max_steps"]) * ts,
            "path_length_m": float(np.linalg.norm(np.diff(states[:, :2], axis=0), axis=1).sum())
            if success else float("nan"),
            "energy_j": float(np.sum(u**2) * ts) if success else float("nan"),
            "success": float(success),
            "collisions": float(sum(i["collision"] for i in infos)),
            "min_clearance_m": float(min(i["clearance"] for i in infos)),
            "reward": trajectory.total_reward,
        }

    def record(self, trajectory: Trajectory) -> dict[str, np.ndarray]:
        return {"states": np.stack([split(o)[0] for o in trajectory.observations]),
                "actions": np.stack([np.asarray(a, float) for a in trajectory.actions])}

    # -- structured lower level -----------------------------------------------------------
    def _obstacles(self, layout: Layout, state: np.ndarray):
        p = state[:2]
        near = np.linalg.norm(layout.centres - p, axis=1) - layout.radii <= self.params["sensing"]
        return layout.centres[near], layout.radii[near]

    def fop(self, obs: np.ndarray) -> FOPData:
        """The robot lower level at this state as arrays (u = (v, w))."""
        p = self.params
        (x, y, th), layout = split(obs)
        ts = p["ts"]
        B = np.array([[ts * np.cos(th), 0.0], [ts * np.sin(th), 0.0], [0.0, ts]])
        centres, radii = self._obstacles(layout, np.array([x, y]))
        H, b = np.zeros((len(radii), 2)), np.zeros(len(radii))
        for j, (c, r) in enumerate(zip(centres, radii, strict=True)):
            n = np.array([x, y]) - c
            dist = max(np.linalg.norm(n), 1e-9)
            n = n / dist
            # n'(p + Ts v d_th - c) >= r + d  <=>  -Ts (n'd_th) v <= n'(p - c) - r - d;
            # a robot already inside the margin (by a rounding) may still stop or leave
            H[j, 0] = -ts * (n @ np.array([np.cos(th), np.sin(th)]))
            b[j] = max(dist - r - p["margin"], 0.0)
        return FOPData(c=np.zeros(2), P=2 * p["c_u"] * np.eye(2), B=B,
                       a=np.array([x, y, th]), relation="soft",
                       weight=np.array([p["c_p"], p["c_p"], p["c_h"]]),
                       H=H if len(radii) else None, b=b if len(radii) else None,
                       lb=np.array([0.0, -p["w_max"]]), ub=np.array([p["v_max"], p["w_max"]]))

    def subgoal_of(self, obs: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The pose an action leads to: (p_{t+1}, th_{t+1}) without wrapping the heading."""
        x, y, th = split(obs)[0]
        v, w = np.asarray(u, dtype=float)
        ts = self.params["ts"]
        return np.array([x + ts * v * np.cos(th), y + ts * v * np.sin(th), th + ts * w])

    def terminal_state(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pose a terminal cost sees, relative to the goal: x = T s + t0 = [R_b'(p -
        goal); th - b], b the goal's bearing from the robot now (so the goal is x = 0 and
        heading straight at it is x_3 = 0)."""
        (x, y, _), layout = split(obs)
        goal = np.asarray(layout.goal, dtype=float)
        b = float(np.arctan2(goal[1] - y, goal[0] - x))
        rot_t = np.array([[np.cos(b), np.sin(b)], [-np.sin(b), np.cos(b)]])
        T = np.zeros((3, 3))
        T[:2, :2], T[2, 2] = rot_t, 1.0
        return T, np.concatenate([-rot_t @ goal, [-b]])

    def demo_symmetries(self, obs: np.ndarray,
                        u: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """The step mirrored in the start-goal line y = 0 (y, heading, the goal's and the
        obstacles' y, and w change sign): the problem is symmetric under it, so the learned
        terms, which do not see the state, must not learn to turn one way (the experts'
        detours go left on some layouts and right on others). The mirror image of a layout
        is a layout, and the expert's mirrored action is its action there."""
        mirrored = np.asarray(obs, dtype=np.float64).copy()
        mirrored[[1, 2, 4]] *= -1.0
        mirrored[6::3] *= -1.0
        v, w = np.asarray(u, dtype=np.float64)
        return [(mirrored, np.array([v, -w]))]

    def terminal_controller(self, V: Any, horizon: int, stability: float, state_map: str,
                            stage_R: np.ndarray | None = None) -> Any:
        """The terminal-cost controller over the exact unicycle, IPOPT with the obstacles
        kept hard (:mod:`tasks.robot.terminal`), instead of the linearized FOP."""
        from tasks.robot.terminal import TerminalNMPC

        return TerminalNMPC(self, V.Q, V.q, horizon, stability, state_map == "task", stage_R)

    def subgoal_to_frame(self, obs: np.ndarray, s: np.ndarray) -> np.ndarray:
        """A pose in the robot's frame, the frame of its features: [R(th)'(p' - p);
        th' - th], the displacement ahead and to the left and the turn."""
        x, y, th = split(obs)[0]
        s = np.asarray(s, dtype=float)
        c, sn = np.cos(th), np.sin(th)
        dx, dy = s[0] - x, s[1] - y
        return np.array([c * dx + sn * dy, -sn * dx + c * dy, s[2] - th])

    def subgoal_from_frame(self, obs: np.ndarray, f: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`subgoal_to_frame`: p + R(th) f[:2], th + f[2]."""
        x, y, th = split(obs)[0]
        f = np.asarray(f, dtype=float)
        c, sn = np.cos(th), np.sin(th)
        return np.array([x + c * f[0] - sn * f[1], y + sn * f[0] + c * f[1], th + f[2]])

    def subgoal_dim(self) -> int:
        """The upper level's action: (forward, lateral, heading) offsets in [-1, 1]."""
        return 3

    def subgoal_from_action(self, obs: np.ndarray, a: np.ndarray) -> np.ndarray:
        """A waypoint offset from the robot in the frame of the goal's bearing b:
        p + R(b) WAYPOINT_REACH ((1 + a_0) / 2, a_1), and the heading b + (pi / 2) a_2.
        a = 0 aims half a reach straight at the goal; the upper level learns the detours.
        The forward offset stops at the goal; the heading target is unwrapped next to the
        robot's heading."""
        x, y, th = split(obs)[0]
        goal = np.asarray(split(obs)[1].goal, dtype=float)
        a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)
        bearing = float(np.arctan2(goal[1] - y, goal[0] - x))
        bearing = th + (bearing - th + np.pi) % (2 * np.pi) - np.pi
        c, s = np.cos(bearing), np.sin(bearing)
        dx = min(WAYPOINT_REACH * (1 + a[0]) / 2, float(np.hypot(*(goal - [x, y]))))
        dy = WAYPOINT_REACH * a[1]
        return np.array([x + c * dx - s * dy, y + s * dx + c * dy, bearing + np.pi / 2 * a[2]])

    def project(self, obs: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Clip (v, w) to the bounds."""
        p = self.params
        return np.clip(np.asarray(u, float), [0.0, -p["w_max"]], [p["v_max"], p["w_max"]])

    def direct_dim(self) -> int:
        """End-to-end action: (v, w) scaled to [-1, 1]."""
        return 2

    def direct_action(self, obs: np.ndarray, a: np.ndarray) -> np.ndarray:
        """(v, w) from a in [-1, 1]^2: v = v_max (a_0 + 1) / 2, w = w_max a_1."""
        a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)
        return np.array([self.params["v_max"] * (a[0] + 1) / 2, self.params["w_max"] * a[1]])

    def features(self, obs: np.ndarray) -> np.ndarray:
        """The policy's input: the goal in the robot's frame, its distance, and each
        obstacle's position in the robot's frame with its clearance."""
        (x, y, th), layout = split(obs)
        c, s = np.cos(th), np.sin(th)
        rot = np.array([[c, s], [-s, c]])
        goal = rot @ (np.asarray(layout.goal) - [x, y])
        obs_rel = (layout.centres - [x, y]) @ rot.T
        clear = layout.clearance(np.array([x, y]))
        return np.concatenate([goal, [np.linalg.norm(goal)], obs_rel.ravel(), clear]).astype(
            np.float32)

    @classmethod
    def report_data(cls, runs: Any, exp_dir: Any) -> dict[str, Any]:
        """The frames of the task's own figures, read from the store
        (:func:`tasks.robot.figures.report_data`)."""
        from tasks.robot.figures import report_data

        return report_data(runs, exp_dir)

    @classmethod
    def report_figures(cls, data: dict[str, Any], out_dir: Any) -> list[tuple[str, Any]]:
        """The task's own figures, drawn from ``data`` alone
        (:func:`tasks.robot.figures.report_figures`)."""
        from tasks.robot.figures import report_figures

        return report_figures(data, out_dir)


def expert_weights(params: dict[str, Any]) -> dict[str, float]:
    """The NMPC's weights: on ||u||^2 the reward's c_u (or ``expert_r``); on the distance
    q = 1 a step and q_N = 5 at the end (``tracking``; ``horizon-reward`` uses the
    reward's own 10 ||p_N - goal|| instead)."""
    r = params["c_u"] if params["expert_r"] is None else params["expert_r"]
    return {"q": 1.0, "r": r, "q_terminal": 5.0}


class _ExpertFor:
    """The NMPC expert, rebuilt whenever an episode's layout differs from the last one."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.counters = {"mpc_failures": 0}
        self._mpc: NMPCExpert | None = None
        self._key: bytes | None = None

    def reset(self, seed: int | None) -> None:
        if self._mpc is not None:
            self._mpc.reset(seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        state, layout = split(obs)
        key = np.asarray(obs)[3:].tobytes()
        if self._mpc is None or key != self._key:
            p = self.robot.params
            if self._mpc is not None:
                self.counters["mpc_failures"] += self._mpc.counters["mpc_failures"]
            self._mpc = NMPCExpert(layout, p["ts"], p["v_max"], p["w_max"], p["margin"],
                                   p["mpc_horizon"], **expert_weights(p),
                                   field=self.robot.field, cost=p["expert_cost"])
            self._key = key
        u = self._mpc.act(state)
        self.counters["mpc_failures"] = self._mpc.counters["mpc_failures"]
        return u


__all__ = ["Robot", "unicycle"]
