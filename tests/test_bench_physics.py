"""The physics benchmark's measurement functions on hand-made trajectories, and the candidate
scaffolding (install, restore, refuse bad settings)."""

from __future__ import annotations

import numpy as np
import pytest

from envs import drive, robot
from experiments.bench import physics_checks as pc
from experiments.bench.physics import _worst, parse_args
from experiments.bench.physics_model import CURRENT, LEGACY, Candidate, applied, contact_edit, reference_of


def traj(xy, yaw, z=0.3):
    """(T, 7) free-joint poses with the given xy (T, 2) and yaw (T,)."""
    yaw = np.asarray(yaw, float)
    q = np.zeros((len(yaw), 7))
    q[:, :2], q[:, 2] = xy, z
    q[:, 3], q[:, 6] = np.cos(yaw / 2), np.sin(yaw / 2)
    return q


def test_yaw_is_unwrapped_across_pi():
    yaw = np.linspace(0, 3 * np.pi, 50)  # 1.5 turns: wrapped arctan2 would jump by 2 pi
    q = traj(np.zeros((50, 2)), yaw)
    np.testing.assert_allclose(pc.yaw_of(q), yaw, atol=1e-9)
    assert pc.yaw_change(q) == pytest.approx(3 * np.pi)
    assert pc.yaw_change(traj(np.zeros((50, 2)), -yaw)) == pytest.approx(-3 * np.pi)


def test_end_point_gap_and_path_length():
    t = np.linspace(0, 1, 11)[:, None]
    a = traj(np.hstack([3 * t, 0 * t]), np.zeros(11))
    b = traj(np.hstack([3 * t, 4 * t]), np.zeros(11))
    assert pc.end_point_gap(a, b) == pytest.approx(4.0)
    assert pc.path_length(a) == pytest.approx(3.0) and pc.path_length(b) == pytest.approx(5.0)
    batch = np.stack([a, b])
    np.testing.assert_allclose(pc.end_point_gap(batch, batch[::-1]), [4.0, 4.0])


def test_yaw_gap_is_relative_above_the_floor_and_absolute_below():
    z = np.zeros((2, 2))
    ref, turned_more = traj(z, [0, 2.0]), traj(z, [0, 2.1])
    assert pc.yaw_change_gap_pct(turned_more, ref) == pytest.approx(5.0)  # 0.1 / 2 rad
    straight, drifted = traj(z, [0, 0.0]), traj(z, [0, 0.03])
    assert pc.yaw_change_gap_pct(drifted, straight) == pytest.approx(3.0)  # 0.03 / (1 rad floor)


def test_creep_counts_only_after_settling():
    xy = np.zeros((111, 2))
    xy[:10, 0] = np.linspace(0, 0.5, 10)  # the reset drop: ignored
    xy[10:, 0] = 0.5 + np.linspace(0, 0.01, 101)  # 1 cm in 10 s
    q = traj(xy, np.zeros(111))
    q[:10, 2] = np.linspace(0.4, 0.3, 10)
    assert pc.creep(q, 10) == pytest.approx(0.01)
    assert pc.relative_error_pct(1.1, 1.0, 1.0) == pytest.approx(10.0)


def test_tilt_of_a_rolled_body():
    q = np.zeros((1, 7))
    q[0, 3], q[0, 4] = np.cos(np.radians(25)), np.sin(np.radians(25))  # 50 deg about x
    assert pc.tilt_deg(q)[0] == pytest.approx(50.0)


def test_candidate_is_installed_and_restored():
    kv, xml, setpoints = robot.DRIVE_KV, robot.robot_xml, drive.setpoints
    cand = Candidate("t", {"DRIVE_KV": 99.0}, contact_edit(solimp="0.99 0.999 0.001"))
    hf = robot.HfieldSpec(8, 8, 5.0, 5.0, 1.0)
    with applied(cand):
        assert robot.DRIVE_KV == 99.0
        model = robot.build_model(hf, np.zeros((8, 8)))
        assert model.actuator_gainprm[model.actuator("forward").id][0] == 99.0
        assert np.allclose(model.geom_solimp[model.geom("terrain").id][:2], [0.99, 0.999])
    assert robot.DRIVE_KV == kv and robot.robot_xml is xml and drive.setpoints is setpoints
    model = robot.build_model(hf, np.zeros((8, 8)))
    assert model.nq == 7 and model.nu == 3  # a rigid body with three drive servos


def test_legacy_candidate_is_the_wheel_robot():
    """The pre-issue-16 robot: four hinged wheels with friction and a wheel-speed map."""
    import jax.numpy as jnp

    hf = robot.HfieldSpec(8, 8, 5.0, 5.0, 1.0)
    with applied(LEGACY):
        model = robot.build_model(hf, np.zeros((8, 8)))
        assert model.nq == 7 + 4 and model.nu == 4
        assert model.geom_condim[model.geom("front_left").id] == 3
        ctrl, _ = drive.setpoints(jnp.asarray(1.0), jnp.asarray(0.0), jnp.zeros(11), 0.0, jnp.zeros(3))
    np.testing.assert_allclose(np.asarray(ctrl), np.full(4, 1.0 / robot.WHEEL_RADIUS), rtol=1e-6)


@pytest.mark.parametrize("cand,match", [
    (Candidate("a", {"NO_SUCH": 1}), "unknown envs.robot constant"),
    (Candidate("b", {"TIMESTEP": 0.01}), "control period"),
    (Candidate("c", {}, (("<nothing like this>", ""),)), "not found"),
])
def test_bad_candidates_are_refused(cand, match):
    with pytest.raises(ValueError, match=match):
        with applied(cand):
            robot.build_model(robot.HfieldSpec(8, 8, 5.0, 5.0, 1.0), np.zeros((8, 8)))
    assert not hasattr(robot, "NO_SUCH") and robot.TIMESTEP == 0.02


def test_worst_case_over_ragged_start_sets():
    """A default start set has one key, a calibrated one several: the summary must take both."""
    assert _worst([[0.1], [0.3, 0.2], [[0.05, None], [0.4]]]) == 0.4
    assert _worst([[None]]) is None


def test_cli_refuses_unknown_names():
    with pytest.raises(SystemExit):
        parse_args(["--candidates", "nope"])
    with pytest.raises(SystemExit):
        parse_args(["--scenarios", "moon"])
    args = parse_args(["--quick"])
    assert args.candidates[0] == "current" and args.scenarios == ["goal"] and "quick" in args.out


def test_reference_pins_the_effective_contact_time_constant():
    """At dt 0.02 MuJoCo clamps solref 0.02 to 0.04; the dt 0.002 reference must not stiffen it."""
    ref = reference_of(CURRENT)
    hf = robot.HfieldSpec(8, 8, 5.0, 5.0, 1.0)
    with applied(ref):
        m = robot.build_model(hf, np.zeros((8, 8)))
        assert m.opt.timestep == pytest.approx(0.002) and m.opt.iterations == 50
    assert np.allclose(m.geom_solref[m.geom("terrain").id], [0.04, 1.0])
    assert np.allclose(m.geom_solref[m.geom("front_left").id], [0.04, 1.0])
