"""The sensitivity studies' pieces: relative demo noise, the noisy demonstrator, and a fit
judged on held-out expert states without training."""

import numpy as np
import yaml

from bench import cli, rollout, spec
from bench.engine import plan
from bench.storage.results import Results
from methods.bilevel import HeldOutProbe, make_fop, perturb
from methods.noisy_expert import NoisyExpertPolicy
from tasks.scim import SCIM

SMALL = {"steps": 6, "mpc_horizon": 4, "instance": "1f2s"}


def test_demo_noise_is_relative_to_the_actions_scale_and_stays_feasible():
    task = SCIM(**SMALL)
    env = task.make_env(0)
    obs, _ = env.reset(seed=0)
    u = np.asarray(task.expert().act(obs), float)
    assert np.array_equal(perturb(task, obs, u, 0.0, np.random.default_rng(0)), u)
    shifts = []
    for scale in (1.0, 10.0):  # the same relative noise moves a 10x action 10x as far
        big = u * scale
        rng = np.random.default_rng(1)
        raw = big + rng.normal(scale=0.2 * np.linalg.norm(big) / np.sqrt(big.size),
                               size=big.shape)
        noisy = perturb(task, obs, big, 0.2, np.random.default_rng(1))
        np.testing.assert_allclose(noisy, task.project(obs, raw))
        shifts.append(np.abs(raw - big).sum())
    assert np.isclose(shifts[1], 10 * shifts[0])
    env.check_action(perturb(task, obs, u, 0.3, np.random.default_rng(2)))


def test_the_noisy_expert_is_the_expert_at_zero_noise_and_seeded_otherwise():
    task = SCIM(**SMALL)

    def run(noise, seed):
        policy = NoisyExpertPolicy(task, noise, seed=7)
        policy.reset(seed)
        return rollout(task.make_env(seed), policy, seed=seed, reset_policy=False)

    expert = task.expert()
    expert.reset(3)
    clean = rollout(task.make_env(3), expert, seed=3, reset_policy=False)
    np.testing.assert_allclose(np.stack(run(0.0, 3).actions), np.stack(clean.actions))
    a, b = run(0.2, 3), run(0.2, 3)
    np.testing.assert_array_equal(np.stack(a.actions), np.stack(b.actions))  # seeded
    assert not np.allclose(np.stack(a.actions), np.stack(clean.actions))


def test_the_held_out_probe_drives_with_the_expert_and_measures_the_fop():
    task = SCIM(**SMALL)
    probe = HeldOutProbe(task, make_fop(None, 0.0, 1e4))
    probe.reset(5)
    expert = task.expert()
    expert.reset(5)
    driven = rollout(task.make_env(5), probe, seed=5, reset_policy=False)
    own = rollout(task.make_env(5), expert, seed=5, reset_policy=False)
    np.testing.assert_allclose(np.stack(driven.actions), np.stack(own.actions))
    summary = probe.episode_summary()
    assert set(summary) == {"heldout_cosine_similarity", "heldout_manhattan_distance",
                            "heldout_relative_l1"}
    assert 0.0 <= summary["heldout_relative_l1"] and -1 <= summary[
        "heldout_cosine_similarity"] <= 1


def test_a_held_out_evaluation_trains_nothing_and_reports_the_distances(tmp_path):
    data = {
        "name": "k", "profile": "smoke",
        "tasks": {"scim": SMALL},
        "methods": {"bilevel-learned": {"evaluation": "held-out", "n_demos": 4,
                                        "restarts": 0},
                    "bilevel-original": {"evaluation": "held-out"}},
        "grid": {"seed": [0], "bilevel-learned.K": [1, 2]},
        "settings": {"eval_episodes": 1},
        "report": {"table": ["heldout_cosine_similarity", "heldout_manhattan_distance"]},
    }
    path = tmp_path / "k.yaml"
    path.write_text(yaml.safe_dump(data))
    built = plan.build(spec.load(path))
    assert built.count("train") == 0 and built.count("fit") == 2
    code = cli.main(["run", str(path), "--results", str(tmp_path / "r"), "--executor",
                     "serial", "--quiet", "--report", "--out", str(tmp_path / "rep")])
    assert code == 0
    runs = Results(tmp_path / "r" / "k-smoke").runs()
    assert (runs["status"] == "done").all()
    assert runs["heldout_manhattan_distance"].notna().all()
    assert "### heldout_cosine_similarity" in (tmp_path / "rep" / "README.md").read_text()


def test_on_a_planted_task_the_true_terms_are_exact_and_the_plain_fop_is_not():
    """The held-out probe with the planted terms reproduces the expert (distance 0,
    cosine 1); without them the FOP decides otherwise."""
    from methods.structured import FOP
    from tasks.planted import Planted

    task = Planted(m=6, steps=8)
    p = task.planted

    def probe(fop):
        policy = HeldOutProbe(task, fop)
        policy.reset(11)
        rollout(task.make_env(11), policy, seed=11, reset_policy=False)
        return policy.episode_summary()

    exact = probe(FOP(p.theta, p.nu, l=p.l))
    plain = probe(FOP(l=p.l))
    assert exact["heldout_relative_l1"] < 1e-5 and exact["heldout_cosine_similarity"] > 1 - 1e-8
    assert plain["heldout_relative_l1"] > 0.05
