"""The physics world's disturbances (marcha.physics.disturb, Variant, World.push) and the bridge's
options for them: each does what it says, with real numbers, and bad values are refused by name."""
import io
import math
from dataclasses import replace

import numpy as np
import pytest

from marcha.gait import reference as gref
from marcha.gait.params import default_params
from marcha.physics import bridge, disturb, lockstep
from marcha.physics.disturb import DisturbanceError, Push, parse_push, push_time_s
from marcha.physics.variant import Variant
from marcha.physics.world import World


def _in_air(world: World) -> World:
    """The robot lifted 0.5 m off the floor: no contact, so only the push (and gravity, along -z)
    changes its momentum."""
    world.data.qpos[2] += 0.5
    world._mj.mj_forward(world.model, world.data)
    world.step(1)
    return world


def _com_velocity(world: World) -> np.ndarray:
    return world.momentum()[1] / world.total_mass_kg()


@pytest.mark.parametrize("direction, dv", [("+x", 0.30), ("-x", 0.12), ("+y", 0.48), ("-y", 0.2), (45.0, 0.25)])
def test_a_push_changes_the_robots_velocity_by_dv(direction, dv):
    w = _in_air(World())
    v0 = _com_velocity(w)
    p = Push(dv, direction).check()
    w.push(p.dv_m_s, p.angle_deg, p.duration_s)
    w.step(25)
    dvel = _com_velocity(w) - v0
    a = math.radians(p.angle_deg)
    assert dvel[:2] == pytest.approx([dv * math.cos(a), dv * math.sin(a)], abs=5e-4)
    # gravity alone on z (the servos' armature, joint inertia outside the bodies' momentum, moves it a little)
    assert dvel[2] == pytest.approx(-9.80665 * 0.025, rel=5e-3)
    assert w.pushes[0]["impulse_ns"] == pytest.approx(w.total_mass_kg() * dv)
    assert w.pushes[0]["duration_s"] == pytest.approx(0.020)
    assert (w.data.xfrc_applied == 0).all()                             # the force ended


def test_a_push_acts_from_its_time_for_20_ms_only():
    w = _in_air(World())
    w.push(0.2, 0.0, at_s=0.050)
    v0 = _com_velocity(w)
    w.step(40)                                  # to 41 ms: nothing yet
    assert _com_velocity(w)[0] == pytest.approx(v0[0], abs=1e-9)
    w.step(15)                                  # to 56 ms: 6 of its 20 steps done, of which momentum() sees 5
    assert _com_velocity(w)[0] - v0[0] == pytest.approx(0.2 * 5 / 20, abs=1e-3)   # (the state at the last step's start)
    w.step(30)
    assert _com_velocity(w)[0] - v0[0] == pytest.approx(0.2, abs=2e-4)
    with pytest.raises(ValueError, match="already at"):
        w.push(0.1, 0.0, at_s=0.01)


def test_a_push_on_the_standing_robot_is_its_impulse_less_the_floors():
    """Standing (straight legs), the floor's friction takes part of a sideways push's impulse: the
    robot's momentum changes by the push's impulse plus the floor's over the push (within 3 % of the
    push), the pelvis moves off at about 3/4 of dv and the robot comes back to rest."""
    import mujoco
    w = World()
    w.step(200)
    m, d = w.model, w.data
    p0, v0 = w.momentum()[1], d.qvel[0:3].copy()
    rec = w.push(0.1, 90.0)
    floor, f6 = np.zeros(3), np.zeros(6)
    for _ in range(21):
        w.step(1)
        for c in range(d.ncon):
            mujoco.mj_contactForce(m, d, c, f6)
            floor += d.contact[c].frame.reshape(3, 3).T @ f6[:3] * w.timestep_s
    dp = w.momentum()[1] - p0
    assert rec["impulse_ns"] == pytest.approx(w.total_mass_kg() * 0.1)
    assert dp[1] == pytest.approx(rec["impulse_ns"] + floor[1], abs=0.03 * rec["impulse_ns"])
    assert -0.5 * rec["impulse_ns"] < floor[1] < -0.2 * rec["impulse_ns"]
    assert 0.06 <= d.qvel[1] - v0[1] <= 0.09
    w.step(500)
    assert abs(d.qvel[1]) < 0.005


def test_push_times_are_the_phases_of_the_gait_reference():
    gait = replace(default_params().gait, k=12)        # T 1.0, Tss 0.7, Tsd 0.3
    ref = gref.reference(gait)
    want = {"start-single": 6.30, "mid-single": 6.64, "end-single": 6.98, "mid-double": 7.14}
    for phase, t in want.items():
        p = Push(0.2, "+x", phase)
        assert push_time_s(p, gait) == pytest.approx(t)
        # the 20 ms of the push lie inside the phase of step 6 (k // 2) of the reference
        for u in (t + 0.001, t + 0.019):
            i = int(np.searchsorted(ref.t - ref.t[0], u)) - 1
            assert ref.step[i] == 6
            assert ref.phase[i] == (gref.PHASE_DOUBLE if phase == "mid-double" else gref.PHASE_SINGLE)
        assert disturb.support_text(p, gait) == "right" and ref.support[i] in (gref.SUPPORT_RIGHT, gref.SUPPORT_BOTH)
    assert push_time_s(Push(0.2, "+x", "start-single", step=3), gait) == pytest.approx(3.30)
    assert disturb.support_text(Push(0.2, "+x", "start-single", step=3), gait) == "left"
    assert push_time_s(Push(0.2, "+x", at_s=2.5), gait) == 2.5
    with pytest.raises(DisturbanceError, match="push step 12: the walk has 12 steps"):
        push_time_s(Push(0.2, "+x", "mid-single", step=12), gait)


@pytest.mark.parametrize("text, reason", [
    ("0.3,+x", "DV,DIR,PHASE"), ("fast,+x,mid-single", "dv 'fast' is not a number"),
    ("0.3,up,mid-single", "direction 'up': one of"), ("0.3,+x,late", "phase 'late': one of start-single"),
    ("4,+x,mid-single", "dv = 4.0 m/s outside 0..3"), ("-0.1,+x,mid-single", "outside 0..3"),
    ("0.3,+x,mid-single,a", "step 'a' is not a step index"), ("0.3,400,mid-single", "an angle -360..360"),
    ("0.3,+x,t=x", "t= takes the walk time"), ("0.3,+x,t=1,2", "a step goes with a phase"),
    ("0.3,+x,mid-single,ms=500", "duration 0.5 s outside 0.001..0.2")])
def test_bad_pushes_are_refused_with_the_field(text, reason):
    with pytest.raises(DisturbanceError, match=reason.replace("(", r"\(").replace(".", r"\.")):
        parse_push(text)


def test_push_text_round_trips():
    for p in (Push(0.26, "-y", "end-single", 4), Push(0.3, 30.0, at_s=4.25), Push(0.1, "+x", "mid-double", None, None, 0.01)):
        assert parse_push(p.arg()) == p


def test_a_slope_tilts_gravity_by_its_angle_and_the_floor_reaction_with_it():
    g = 9.80665
    for up, across in ((10.0, 0.0), (-7.5, 0.0), (0.0, 6.0), (5.0, -4.0)):
        w = World(variant=Variant("s", slope_deg=up, cross_slope_deg=across))
        grav = np.array(w.model.opt.gravity)
        assert np.linalg.norm(grav) == pytest.approx(g)
        assert math.degrees(math.acos(-grav[2] / g)) == pytest.approx(
            math.degrees(math.acos(math.cos(math.radians(up)) * math.cos(math.radians(across)))), abs=1e-9)
        assert math.degrees(math.asin(-grav[0] / g)) == pytest.approx(up, abs=1e-9)   # uphill: gravity towards -x
        # standing still on the slope, the floor's mean reaction is the weight, tilted by the slope
        w.step(300)
        before = w.momentum()
        w.step(500)
        _, p1, _, _ = w.momentum()
        f = (p1 - before[1]) / 0.5 - w.total_mass_kg() * grav
        assert np.linalg.norm(f) == pytest.approx(w.total_mass_kg() * g, rel=0.01)
        assert math.degrees(math.atan2(f[0], f[2])) == pytest.approx(up, abs=0.2)     # the floor pushes uphill
        assert f / np.linalg.norm(f) == pytest.approx(-grav / g, abs=3e-3)
    with pytest.raises(ValueError, match="slope_deg = 31.0 outside -30..30"):
        World(variant=Variant("s", slope_deg=31.0))


@pytest.mark.parametrize("shape", ["dome", "box"])
def test_bumps_have_their_seeded_heights_and_leave_the_stand_clear(shape):
    import mujoco
    h = 6.0
    w = World(variant=Variant("b", bumps_mm=h, bumps_seed=7, bumps_shape=shape), feet_origin_mm=(0.0, 0.0))
    bumps = w.bumps
    assert len(bumps) > 50
    heights = np.array([b.h_mm for b in bumps])
    assert heights.max() <= h and heights.min() >= disturb.BUMP_LOW * h and heights.max() > 0.97 * h
    assert bumps == disturb.bump_layout(h, 7, shape)                        # the seed makes the floor
    assert bumps != disturb.bump_layout(h, 8, shape)
    other = disturb.bump_layout(3.0, 7, shape)                              # the layout does not depend on the height
    assert [(b.x_mm, b.y_mm, b.sx_mm) for b in other] == [(b.x_mm, b.y_mm, b.sx_mm) for b in bumps]
    assert [b.h_mm for b in other] == pytest.approx(list(heights / 2.0))
    # the physics floor is the layout: a ray down onto each bump's centre meets its top
    geomid = np.zeros(1, dtype=np.int32)
    for i, b in enumerate(bumps[:20]):
        d = mujoco.mj_ray(w.model, w.data, np.array([b.x_mm, b.y_mm, 100.0]) / 1000.0, np.array([0, 0, -1.0]),
                          None, 1, -1, geomid)
        assert 100.0 - d * 1000.0 == pytest.approx(disturb.floor_height_mm(bumps, b.x_mm, b.y_mm), abs=1e-6)
        assert w.model.geom(int(geomid[0])).name.startswith("bump")
    # the stand: nothing in the band of x the soles stand in; the default standing pose touches the floor only
    for b in bumps:
        assert b.x_mm - b.radius_mm >= disturb.CLEAR_X_MM[1] or b.x_mm + b.radius_mm <= disturb.CLEAR_X_MM[0]
    from marcha.optimize.walks import walk_joints
    _, q, _ = walk_joints(default_params(), "ik")
    w.reset_standing(q[0])
    soles = w.sole_poses()[0]
    assert soles[:, 0].mean() == pytest.approx(0.0, abs=1e-6) and soles[:, 1].mean() == pytest.approx(0.0, abs=1e-6)
    assert (soles[:, 0] + 50.0 + 15.0 <= disturb.CLEAR_X_MM[1]).all()
    w.step(300)
    c = w.contacts()
    assert not c["other_contact"] and c["sole_n"].sum() == pytest.approx(14.84, rel=0.01)
    geoms = {w.model.geom(int(g)).name for pair in w.data.contact.geom[:w.data.ncon] for g in pair}
    assert not any(n.startswith("bump") for n in geoms)


def test_bump_values_are_refused_by_name():
    with pytest.raises(ValueError, match="bumps_mm = 16.0 outside 0..15"):
        Variant("b", bumps_mm=16.0).check()
    with pytest.raises(ValueError, match="bumps_seed = -1: an integer"):
        Variant("b", bumps_mm=2.0, bumps_seed=-1).check()
    with pytest.raises(ValueError, match="bumps_shape = 'cone': one of dome, box"):
        Variant("b", bumps_mm=2.0, bumps_shape="cone").check()
    with pytest.raises(DisturbanceError, match="seed 1.5"):
        disturb.bump_layout(2.0, 1.5)


def test_rotor_inertia_scales_the_joints_armature():
    nominal = World().model.dof_armature[6:16].copy()
    assert nominal == pytest.approx(8e-8 * 254 ** 2)
    for s in (0.5, 2.0):
        assert World(variant=Variant("r", rotor_inertia_scale=s)).model.dof_armature[6:16] == pytest.approx(s * nominal)
    with pytest.raises(ValueError, match="rotor_inertia_scale = 0.0 outside 0.05..20"):
        Variant("r", rotor_inertia_scale=0.0).check()


def test_the_flat_world_is_unchanged_by_the_disturbance_code():
    """A nominal Variant's world has the floor alone as its ground, g along -z and the armature of
    robot.toml (the robustness tables of the Python playback stay bit for bit)."""
    w = World()
    assert w.bumps == [] and list(w.model.opt.gravity) == [0.0, 0.0, -9.80665]
    assert w.model.ngeom == World(variant=Variant("s", slope_deg=3.0)).model.ngeom


# ---------------------------------------------------------------- the bridge's options
def test_variant_options_round_trip_through_the_bridge():
    v = Variant("x", slope_factor=2.0, friction=0.5, link_mass_scale=1.1, torso_mass_scale=0.9, latency_s=0.01,
                rotor_inertia_scale=0.5, slope_deg=-4.5, cross_slope_deg=3.0, bumps_mm=4.0, bumps_seed=9,
                bumps_shape="box", push=Push(0.25, "-y", "end-single", 5))
    a = bridge.parser().parse_args(bridge.variant_options(v) + ["--record", "/dev/null"])
    got, rec, feet = bridge._world_setup(a)
    assert replace(got, name="x") == replace(v, push=None)
    assert rec.push == v.push and rec.push_time_s == pytest.approx(0.3 + 5 * 1.0 + 0.7 - 0.02)   # defaults' k 6
    assert feet == (0.0, 0.0)                    # an uneven floor: the soles centred on the origin
    assert bridge.variant_options(Variant("nominal")) == []


@pytest.mark.parametrize("argv, reason", [
    (["--bumps-mm", "20"], "--bumps-mm = 20.0 outside 0..15"),
    (["--slope-deg", "45"], "--slope-deg = 45.0 outside -30..30"),
    (["--rotor-inertia-scale", "0"], "--rotor-inertia-scale = 0.0 outside 0.05..20"),
    (["--push", "0.3,+x,soon"], "phase 'soon': one of"),
    (["--push", "0.3,+x,mid-single", "--no-stand"], "--push needs the stand"),
    (["--push", "0.3,+x,mid-single,9"], "push step 9: the walk has 6 steps"),
    (["--push", "0.3,+x,mid-single", "--steps", "1"], "--steps 1 outside 2..200"),
    (["--stop-on-fall"], "--stop-on-fall needs --record"),
    (["--bumps-shape", "cone", "--bumps-mm", "1"], "--bumps-shape = 'cone': one of dome, box"),
])
def test_the_bridge_refuses_bad_options_at_the_handshake(argv, reason, monkeypatch, capsys):
    import sys
    stdin = io.BytesIO(lockstep.handshake_line(10, 1000))
    stdout = io.BytesIO()
    wrappers = io.TextIOWrapper(stdin), io.TextIOWrapper(stdout)     # kept: main() swaps sys.stdout away
    monkeypatch.setattr(sys, "stdin", wrappers[0])
    monkeypatch.setattr(sys, "stdout", wrappers[1])
    assert bridge.main(argv) == 2
    answer = stdout.getvalue().decode()
    assert answer.startswith(f"MARCHA-LOCKSTEP {lockstep.VERSION} error ") and reason in answer, answer
    assert reason in capsys.readouterr().err


def test_the_recorder_finds_the_walk_and_pushes_at_its_time():
    """Frames of a robot put on the stand, released, holding, then walking (a goal change at frame 700):
    the walk's start is that frame, the push starts push_time_s later in lockstep time, and the record's
    rows lie on the walk's 10 ms grid."""
    from marcha.physics.recorder import WalkRecorder
    from marcha.optimize.walks import walk_joints
    _, q, _ = walk_joints(default_params(), "ik")
    w = World()
    stand = w.joint_to_units(q[0]).tolist()
    row = dict(torque_enable=1, moving_speed=0, torque_limit=1023, punch=32, cw_compliance_margin=1,
               ccw_compliance_margin=1, cw_compliance_slope=16, ccw_compliance_slope=16)
    frames = [lockstep.handshake_line(10, 1000)]
    for f in range(900):
        goals = stand if f < 700 else [g + (1 if j == 1 else 0) for j, g in enumerate(stand)]
        on = 1 if f >= 100 else 0
        frames.append(lockstep.encode_command(f, f * 1000, 1000, [dict(row, id=j, goal=goals[j], torque_enable=on)
                                                                for j in range(10)]))
    rec = WalkRecorder(Push(0.1, "+y", at_s=0.05), 0.05)
    assert bridge.serve(lambda: w, io.BytesIO(b"".join(frames)), io.BytesIO(), recorder=rec) == 0
    assert rec.release_frame == 100 + bridge.SETTLE_FRAMES - 1      # the 20th steady frame already steps
    assert rec.walk_frame == 700
    # world time runs from the release: the push at walk start (frame 700) + 50 ms
    assert rec.pushes[0]["start_s"] == pytest.approx((700 - rec.release_frame) * 0.001 + 0.05)
    t = np.array(rec.rec.t)
    walk_rows = t[t > 0.7005]
    assert np.allclose((walk_rows - 0.700) / 0.01, np.round((walk_rows - 0.700) / 0.01))
    assert rec.fell_at_s is None
