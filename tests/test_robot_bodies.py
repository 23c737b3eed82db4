"""benchmarks/robot_bodies.py: the bodies, the retuned reference's search, and the two
readings of "loses at most 10 %" counted on hand-made cells."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks import robot_bodies as rb
from envs.swing import rollout
from envs.swing.control import ReferenceController


def test_the_bodies_are_the_model_each_scale_alone_then_reproducible_draws():
    bodies = rb.bodies(5, quick=False)
    assert bodies[0] == {}
    alone = bodies[1:17]
    assert sorted((k, v) for b in alone for k, v in b.items()) == sorted(
        (name, s) for name in rb.SCALES for s in rb.ALONE
    )
    drawn = bodies[17:]
    assert len(drawn) == 5 and drawn == rb.bodies(5, quick=False)[17:]
    assert all(set(b) == set(rb.SCALES) and all(0.8 <= v <= 1.2 for v in b.values())
               for b in drawn)  # fmt: skip


def test_the_retuned_reference_is_the_best_of_its_search():
    """The seated search holds the delay-aware reference itself (lead 0.25 s, the model's
    frequency): its best can be no lower, and it is one of the runs it reports."""
    body = {"geometry_scale": 0.8}
    job = ("rotational", 0.2, body, [], 20.0, (0.0, 0.25))
    cell = rb.one_body(job)
    world = {"action_delay_s": 0.2, "initial_push_deg": 13.25, **body}
    runs = {(lead, which): rollout(ReferenceController("rotational", lead_s=lead, omega=omega,
                                                       delay_s=0.2),
                                   "rotational", seed=0, episode_seconds=20.0,
                                   **world)["amplitude_deg"]
            for lead in (0.0, 0.25)
            for which, omega in (("model", None), ("body", cell["omega_body"]))}  # fmt: skip
    best = cell["retuned"]
    assert best["amplitude"] == max(runs.values())
    assert runs[(best["lead_s"], best["omega"])] == best["amplitude"]
    assert best["amplitude"] >= cell["reference"] == runs[(0.25, "model")]


def _cell(body, delay, mine, reference, retuned):
    return {"mode": "rotational", "delay": delay, "body": body, "policies": {"p": mine},
            "reference": reference, "retuned": {"amplitude": retuned, "lead_s": 0.1,
                                                "omega": "model"}}  # fmt: skip


def test_the_three_readings_are_counted_as_by_hand():
    """On the model the policy swings 10 deg (best known 12). Body A: the best known drops to
    6 (the physics keeps half) and the policy gets 5.5: 45 % below its own 10, yet 0.917 of the
    best there. Body B: best 12, policy 10.5: within 10 % of its own, 0.875 of the best. Body
    C: the best known keeps 12, the policy falls to 8.5: its own loss (0.708 of the best)."""
    cells = []
    for delay in rb.DELAYS:
        cells += [_cell({}, delay, 10.0, 11.0, 12.0),
                  _cell({"rod_length_scale": 1.2}, delay, 5.5, 5.0, 6.0),
                  _cell({"damping_scale": 0.8}, delay, 10.5, 12.0, 11.0),
                  _cell({"mass_scale": 1.1}, delay, 8.5, 11.0, 12.0)]  # fmt: skip
    rows, targets = rb.summary(cells, [("rotational", Path("p"))])
    assert len(rows) == 2 + len(rb.DELAYS)
    words, physics, best = targets[:3]
    assert not words.met and words.measured == "1 of 3 (the best known: 2 of 3)"
    assert not physics.met and physics.measured == "1 (mass 1.1)"
    assert not best.met and best.measured == "1, worst 0.708"
    assert "0.708 (mass 1.1)" in rows[2]
    fine = [c for c in cells if c["body"] != {"mass_scale": 1.1}]
    _, targets = rb.summary(fine, [("rotational", Path("p"))])
    assert not targets[0].met and targets[1].met and targets[1].measured == "0 (none)"


@pytest.mark.parametrize("argv", [["rotational:/no/such/dir"], ["sideways:."], ["--drawn", "-1"]])
def test_bad_arguments_are_one_error_line_and_exit_2(argv, capsys):
    assert rb.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
