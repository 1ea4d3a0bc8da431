"""`linearize` of a vehicle that cannot hover (REMUS 100): the identified model about the cruise
trim, checked against the plant's response to a small step of each fin, and its signs."""

from __future__ import annotations

import json
import math

import numpy as np

from odyssey_sim.cli import app as cli
from odyssey_sim.plant.identification import (
    TRANSIT_STATES,
    linearize_transit,
    transit_step_response,
)


def test_linearize_json_for_remus_is_about_cruise(capsys):
    assert cli.main(["linearize", "--vehicle", "remus100", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["about"] == "cruise" and "no analytic model" in out["comparison"]
    assert out["analytic"] is None and out["max_rel_diff"] == {"A": None, "B": None}
    assert out["state"] == list(TRANSIT_STATES) and out["inputs"] == ["rudder", "stern_plane"]
    trim = out["trim"]
    assert trim["rpm"] == 1525.0 and trim["fins_rad"] == {"rudder": 0.0, "stern_plane": 0.0}
    assert 2.4 < trim["speed_m_s"] < 2.7  # Fossen: 2.5 m/s at 1525 rpm
    assert abs(trim["residual"]["u"]) < 1e-9  # the trim is an equilibrium in surge
    assert np.shape(out["mujoco"]["A"]) == (10, 10) and np.shape(out["mujoco"]["B"]) == (10, 2)
    # the stern planes act in the vertical plane, within 1 %; the rudder in the horizontal one
    # within 3 % (the quadratic cross-flow drag in sway is what is left: it shrinks with the
    # step, 0.4 % at 0.05 deg)
    checks = out["step_check"]
    assert checks["stern_plane"]["plane"] == "vertical"
    assert checks["stern_plane"]["max_rel_error"] < 0.01
    assert checks["rudder"]["plane"] == "horizontal"
    assert checks["rudder"]["max_rel_error"] < 0.03


def test_linearize_table_says_which_comparison(capsys):
    assert cli.main(["linearize", "--vehicle", "remus100"]) == 0
    text = capsys.readouterr().out
    assert "cannot hover: linearized about its cruise trim" in text
    assert "no analytic model about cruise" in text and "stern_plane (vertical plane)" in text


def test_hover_vehicles_say_which_comparison(capsys):
    assert cli.main(["linearize", "--vehicle", "odyssey4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["about"] == "hover" and out["max_rel_diff"]["A"] < 1e-3


def test_fin_signs_have_their_physical_reason():
    # A positive stern-plane angle lifts the tail (lift along -z, Fossen's Z_s = -1/2 rho U^2
    # A_s C_L delta_s at x = -L/2): the heave force is up (w_dot < 0) and the moment pitches the
    # nose down (q_dot < 0); then the nose-down hull dives (theta < 0, Z grows). A positive
    # rudder angle pushes the tail to port (-y): the nose turns to starboard (r_dot > 0, psi
    # grows) and the hull slides to port (v < 0).
    model, speed = linearize_transit("remus100", 1525.0, speed_guess=2.0)
    b = dict(zip(model.input_names, model.B.T, strict=True))
    i = {n: TRANSIT_STATES.index(n) for n in TRANSIT_STATES}
    assert b["stern_plane"][i["w"]] < 0 and b["stern_plane"][i["q"]] < 0
    assert b["rudder"][i["r"]] > 0 and b["rudder"][i["v"]] < 0
    angle = math.radians(0.25)
    _, plant, linear = transit_step_response(
        "remus100", model, speed, 1525.0, "stern_plane", angle, 1.0
    )
    assert plant[-1, i["theta"]] < 0 and plant[-1, i["Z"]] > 0
    assert np.sign(linear[-1, i["theta"]]) == np.sign(plant[-1, i["theta"]])
    _, plant, _ = transit_step_response("remus100", model, speed, 1525.0, "rudder", angle, 1.0)
    assert plant[-1, i["r"]] > 0 and plant[-1, i["psi"]] > 0 and plant[-1, i["v"]] < 0
