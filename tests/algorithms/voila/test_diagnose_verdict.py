"""diagnose says what it found before its numbers: tracks, informative (with the thresholds), pays parking's place."""

from algorithms.voila.diagnose import BEATS_OFF_PATH_MIN, TRACKS_MIN, verdict


def _result(tracking, beats_offset, beats_rotated, margin):
    return {"tracking_accuracy": tracking, "reward_beats_offset": beats_offset,
            "reward_beats_rotated": beats_rotated, "alive_margin": margin}


def test_the_verdict_follows_the_thresholds_it_prints():
    good = verdict(_result(0.98, 0.9, 0.8, 0.2))
    assert good["tracks"].startswith("yes") and good["informative"].startswith("yes")
    assert f"threshold {TRACKS_MIN:g}" in good["tracks"] and f"threshold {BEATS_OFF_PATH_MIN:g}" in good["informative"]
    assert verdict(_result(TRACKS_MIN - 0.01, 0.9, 0.8, 0.2))["tracks"].startswith("no")
    assert verdict(_result(0.98, 0.9, 0.3, 0.2))["informative"].startswith("no")  # the rotated path pays as well
    assert verdict(_result(0.98, 0.9, 0.8, -0.01))["informative"].startswith("no")  # on the path pays no more
    assert "benchmarks.diagnostics.rewards" in good["pays parking"]


def test_a_video_without_poses_says_what_it_could_not_measure():
    found = verdict({"n_demo_frames": 12, "density_next": 0.4})
    assert found["tracks"].startswith("not measured") and found["informative"].startswith("not measured")
