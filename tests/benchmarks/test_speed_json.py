"""``python -m benchmarks.speed gaifo --json`` prints one JSON object a script can check (issue 16)."""

import json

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
    try:
        gaifo.main(["--env", "dummy", "--steps", "32", "--n-envs", "1", "--n-steps", "64"])
    except SystemExit as exit_:
        assert exit_.code == 2
    assert "less than one rollout" in capsys.readouterr().err
