"""benchmarks/robot.py's grid logic without training anything: the `--policies` filter's bad
input, and issue 35's targets computed from hand-made cells (hand arithmetic below)."""

from __future__ import annotations

from benchmarks import robot
from benchmarks.robot import DELAY_AWARE, NAO_BQSA, REFERENCE, TOLD, robot_targets


def test_policies_matching_nothing_is_one_error_line(capsys):
    assert robot.main(["--policies", "no-such-policy"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --policies no-such-policy")


def test_targets_from_hand_made_cells():
    # Seated, ideal reference at 0 ms: 10 deg. nao bqsa at 200 ms: 9 deg on the ideal body
    # (0.900 of 10: >= 0.85); bodies +-20 %: 8, 8.5, 7 (median 8: 1 - 8/9 = 11.1 % lost, not
    # met); the delay-aware reference in the same bodies 8, 10, 7: ratios 1, 0.85, 1 (worst
    # 0.850, 2 of 3 at >= 0.9, not met). Told the delay: 9.5 deg ideal, 9.5 in every body
    # (0 % lost; ratios 1.1875, 0.95, 1.357: met).
    cells = {
        (REFERENCE, "rotational", 0, 0.0, False): [10.0, 10.0, 10.0],
        (NAO_BQSA, "rotational", 200, 0.0, False): [9.0, 9.0, 9.0],
        (NAO_BQSA, "rotational", 200, 0.2, False): [8.0, 8.5, 7.0],
        (NAO_BQSA + TOLD, "rotational", 200, 0.0, False): [9.5, 9.5, 9.5],
        (NAO_BQSA + TOLD, "rotational", 200, 0.2, False): [9.5, 9.5, 9.5],
        (DELAY_AWARE, "rotational", 200, 0.2, False): [8.0, 10.0, 7.0],
    }
    got = {
        (t.what, t.target): (t.measured, t.met)
        for t in robot_targets(cells, "rotational", (0.0, 0.1, 0.2))
    }
    assert len(got) == 6  # 3 per row at 200 ms; nothing at 300 ms (no cells), no ppo/es cells
    by = {(("told" in what), target): value for (what, target), value in got.items()}
    assert by[False, ">= 0.85 (aim 0.95)"] == ("0.900 (9.00 deg)", True)
    assert by[False, "loses <= 10 %"] == ("+11.1% lost (8.00 vs 9.00 deg)", False)
    assert by[False, ">= 0.90 each"] == ("worst 0.850, 2 of 3", False)
    assert by[True, ">= 0.85 (aim 0.95)"] == ("0.950 (9.50 deg)", True)
    assert by[True, "loses <= 10 %"] == ("+0.0% lost (9.50 vs 9.50 deg)", True)
    assert by[True, ">= 0.90 each"] == ("worst 0.950, 3 of 3", True)


def test_bodies_where_the_reference_stays_still_are_left_out():
    # Seed 2's body: the delay-aware reference 0 deg (no ratio); seeds 0, 1: 9 / 10, 9.5 / 10.
    cells = {
        (REFERENCE, "rotational", 0, 0.0, False): [10.0, 10.0, 10.0],
        (NAO_BQSA, "rotational", 200, 0.0, False): [9.0, 9.0, 9.0],
        (NAO_BQSA, "rotational", 200, 0.2, False): [9.0, 9.5, 0.0],
        (DELAY_AWARE, "rotational", 200, 0.2, False): [10.0, 10.0, 0.0],
    }
    same = [t for t in robot_targets(cells, "rotational", (0.0, 0.2)) if "same body" in t.what]
    assert len(same) == 1 and "1 where it stays at 0 deg left out" in same[0].what
    assert (same[0].measured, same[0].met) == ("worst 0.900, 2 of 2", True)


def test_a_reused_export_must_match_the_runs_preset_settings(tmp_path):
    """`--reuse-policies` keeps an export trained from the same train.py arguments and the same
    preset settings; a record whose preset differs (hyperparams/ALGO.yml edited since) is
    trained again."""
    import json

    from benchmarks.robot_common import policy_argv, preset_settings, train_and_export

    argv = policy_argv("bqsa (table)", "rotational", quick=True)
    where = tmp_path / "bqsa"
    export = train_and_export((argv, str(where), True))
    record = json.loads((where / "argv.json").read_text())
    assert record == {"argv": argv, "export": [], "preset": preset_settings(argv)}
    assert record["preset"]["env_kwargs"]["phase_bins"] == 8  # hyperparams/bqsa.yml's swing
    marker = where / "run" / "kept"
    marker.write_text("")
    assert train_and_export((argv, str(where), True)) == export and marker.exists()
    record["preset"]["alpha"] = 0.123  # as if trained before an edit of the preset
    (where / "argv.json").write_text(json.dumps(record))
    assert train_and_export((argv, str(where), True)) == export and not marker.exists()
    assert json.loads((where / "argv.json").read_text())["preset"] == preset_settings(argv)
