"""``python -m benchmarks.speed gaifo --json`` prints one JSON object a script can check."""

import json

import pytest

from benchmarks.speed import gaifo


def test_gaifo_json_has_the_ratio_and_both_steps_per_s(capsys):
    code = gaifo.main(["--env", "dummy", "--steps", "256", "--n-envs", "1", "--n-steps", "256", "--repeats", "1",
                       "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    ppo, learner = out["steps_per_s"]["ppo_dummy_env"], out["steps_per_s"]["gaifo_dummy_env"]
    assert ppo > 0 and learner > 0
    assert out["ratio_vs_dummy_env"] == ppo / learner
    cpu = out["cpu_steps_per_s"]
    assert out["ratio_vs_dummy_env_cpu"] == cpu["ppo_dummy_env"] / cpu["gaifo_dummy_env"]
    assert "ratio_vs_same_env" not in out  # only what was measured


def test_gaifo_refuses_fewer_steps_than_one_rollout(capsys):
    with pytest.raises(SystemExit) as exit_:
        gaifo.main(["--env", "dummy", "--steps", "32", "--n-envs", "1", "--n-steps", "64"])
    assert exit_.value.code == 2
    assert "less than one rollout" in capsys.readouterr().err


def test_gaifo_profile_needs_the_same_env_run(capsys):
    with pytest.raises(SystemExit) as exit_:
        gaifo.main(["--env", "dummy", "--steps", "256", "--n-envs", "1", "--n-steps", "256", "--profile", "paper"])
    assert exit_.value.code == 2
    assert "--profile sets the same-env run's encoder" in capsys.readouterr().err


@pytest.mark.long  # trains a profile cell
def test_train_profile_takes_the_profiles_encoder_and_reward_and_estimates_its_cell(capsys):
    """``speed train --profile smoke``: the smoke profile's 16-d latent and reward, and a cell estimate that is
    the profile's SAC steps times the measured learning-phase step."""
    from benchmarks.experiment.profiles import resolve_config
    from benchmarks.speed import train

    code = train.main(["--profile", "smoke", "--steps", "10", "--learning-starts", "10", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    smoke = resolve_config("smoke")
    assert out["rae"] == {"arch": smoke.rae.arch, "resolution_px": smoke.rae.resolution_px,
                          "latent_dim": smoke.rae.latent_dim, "render_px": smoke.rae.render_px}
    assert out["reward"] == {"detector": smoke.voila.reward.detector,
                             "resolution_px": smoke.voila.reward.resolution_px}
    assert out["profile_voila_steps"] == smoke.voila.total_steps
    step_ms = sum(out["per_step_ms"].values())  # the parts add up to the learning-phase step by construction
    assert out["profile_voila_cell_train_h"] == pytest.approx(smoke.voila.total_steps * step_ms / 3.6e6)
    limit = out["sac_gradient"]  # the gradient's FLOP from the shapes, beside plain matmuls of those shapes
    assert limit["batch"] == smoke.voila.batch_size and limit["net_arch"] == list(smoke.voila.net_arch)
    assert limit["achieved_flop_per_s"] == pytest.approx(limit["flop_per_step"] / (limit["gradient_ms"] / 1e3))
    assert limit["matmul_flop_per_s_same_shapes"] > 0 and limit["fraction_of_matmul_rate"] > 0


def test_sac_gradient_flop_count_is_what_torch_counts_in_sb3s_train_step():
    """The shape count of :mod:`benchmarks.speed.sac_flops` against torch's own FLOP counter run over one
    ``SAC.train`` gradient step (same products: forwards, both backwards, target critics)."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import Logger
    from torch.utils.flop_counter import FlopCounterMode

    from benchmarks.speed.sac_flops import sac_gradient_gemms, total_flop
    from benchmarks.speed.train import DummyLatentEnv

    model = SAC("MlpPolicy", DummyLatentEnv(10), learning_starts=0, batch_size=16, seed=0, device="cpu",
                policy_kwargs={"net_arch": [32, 24]})
    model.set_logger(Logger(None, []))  # no SB3-<time> folder left in /tmp
    model.learn(20)
    with FlopCounterMode(display=False) as counter:
        model.train(gradient_steps=1, batch_size=16)
    assert counter.get_total_flops() == total_flop(sac_gradient_gemms(10, 2, (32, 24), 16))


def test_reset_search_json_reports_equal_counts_and_the_speed_up(capsys):
    from benchmarks.speed.__main__ import main

    assert main(["reset-search", "--worlds", "voila/Road-01-v0", "--spawns", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    (road,) = out["worlds"]
    assert road["counts_equal"] and road["spawns"] == 2 and road["demo_frames"] > 0
    assert out["speedup_worst"] == road["speedup"] == road["reference_ms"] / road["search_ms"]


@pytest.mark.long  # trains the timing RAE
def test_evaluation_benchmark_checks_that_both_ways_give_the_same_paths(capsys):
    from benchmarks.speed import evaluation

    assert evaluation.main(["--episodes", "2", "--max-steps", "5", "--rounds", "1", "--worlds", "voila/Road-01-v0"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[1].endswith("True") and out.strip().splitlines()[-1].startswith("ratio (fresh env per episode")
