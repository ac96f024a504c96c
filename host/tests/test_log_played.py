"""The played ZMP of a walk log (marcha.device.log_zmp.played_zmp): the ZMP of the trajectory the
servos were sent, from the logged CoMs at the servo ticks, against the host's independent model of
the firmware's playback (marcha.gait.playback + marcha.optimize.played.multibody_zmp), the
analytic ZMP of a sinusoidal CoM, and gaps in the record index."""
import numpy as np
import pytest

from marcha.device import logs, log_report
from marcha.device import log_zmp
from marcha.gait import playback
from marcha.model.robot import ROBOT
from marcha.optimize.played import multibody_zmp

G = ROBOT.g_mm_s2
N = 80                       # instants per window (the default samples_per_step)
T0_US = 10_280               # the first record's device time (a tick: START plays from the next tick)


def write_log(path, com_mm, inst_us, keep=None, end="walk done: test", tick_hz=100, zmp_ref_mm=None, q_rad=None):
    """A walk log CSV (marcha.device.logs.CsvLog, as `marcha walk` writes it) of instants inst_us
    apart whose records carry com_mm (n, 3) and the joint angles q_rad (n, 10; default 0: straight
    legs), rounded to bam16 as the firmware logs them; keep: the record numbers received (the
    others lost)."""
    n = len(com_mm)
    keep = range(n) if keep is None else keep
    zr = np.zeros((n, 2)) if zmp_ref_mm is None else zmp_ref_mm
    qb = np.zeros((n, 10), dtype=int) if q_rad is None else np.rint(np.asarray(q_rad) / logs.RAD_PER_BAM16).astype(int)
    log = logs.CsvLog(path, {"tick_hz": str(tick_hz), "steps": str(n // N - 1), "samples_per_step": str(N)})
    for i in keep:
        um = np.rint(np.asarray(com_mm[i]) * 1000).astype(int)
        rz = np.rint(zr[i] * 1000).astype(int)
        log.add({"index": i, "time_us": T0_US + i * inst_us, "step": i // N, "instant": i % N, "flags": 1,
                 "zmp_ref_x_um": rz[0], "zmp_ref_y_um": rz[1], "zmp_before_x_um": 0, "zmp_before_y_um": 0,
                 "zmp_after_x_um": rz[0], "zmp_after_y_um": rz[1], "com_x_um": um[0], "com_y_um": um[1],
                 "com_z_um": um[2], "fitness": 0, "generations": 0, "cycles": 1, "servo_errors": 0,
                 "q_bam16": qb[i].tolist()})
    rec = {"received": len(list(keep)), "produced": n, "produced_known": True, "lost": n - len(list(keep)),
           "dropped": 0}
    log.close(end, rec)
    return logs.read_log(path)


def sinusoid(t_s, period_s=1.2, ax=20.0, ay=15.0, z0=165.0, az=0.0):
    """A CoM at rest at t = 0 and at whole periods: x = ax (1 - cos wt), y = ay sin^2(wt/2) ..., and
    its analytic ZMP (point mass: zmp = com - z com'' / (g + z''))."""
    w = 2 * np.pi / period_s
    x, xa = ax * (1 - np.cos(w * t_s)), ax * w * w * np.cos(w * t_s)
    y, ya = -ay * (1 - np.cos(w * t_s)), -ay * w * w * np.cos(w * t_s)
    z, za = z0 - az * (1 - np.cos(w * t_s)), -az * w * w * np.cos(w * t_s)
    com = np.stack([x, y, z], 1)
    zmp = np.stack([x - z * xa / (G + za), y - z * ya / (G + za)], 1)
    return com, zmp


def test_instants_at_the_tick_give_the_analytic_zmp_of_a_sinusoidal_com(tmp_path):
    """Instants 10 ms apart (one per tick): the played ZMP is the central second difference at the
    instants, the analytic ZMP within (wh)^2/12 of its dynamic term (+ the um rounding of the log)."""
    n, inst = 3 * N, 10_000
    t = np.arange(n) * inst / 1e6
    com, zmp = sinusoid(t, period_s=1.2)
    log = write_log(tmp_path / "w.csv", com, inst)
    pz = log_zmp.played_zmp(log, body="point mass")
    assert len(pz.t_s) == n and pz.valid.all()
    np.testing.assert_array_equal(pz.t_s, (T0_US + np.arange(n) * inst) / 1e6)
    dyn = np.abs(zmp - com[:, :2]).max()                      # the dynamic term: 20 * w^2 * 165 / g mm
    w, h = 2 * np.pi / 1.2, inst / 1e6
    bound = dyn * (w * h) ** 2 / 12 + 165 / G * 2e-3 / h ** 2 + 1e-6     # + the um rounding through 1/h^2
    inner = slice(1, -1)                                      # the ends: the robot standing before / after
    err = np.abs(pz.zmp[inner] - zmp[inner]).max()
    assert dyn > 5.0 and err < bound, (dyn, err, bound)
    assert err > 0.0


def test_played_zmp_is_the_playback_models_at_the_firmware_timing(tmp_path):
    """Instants 12.5 ms apart (T 1 s / 80), ticks every 10 ms: the played ZMP of the log equals the
    multi-body ZMP (one point mass) of marcha.gait.playback's goals at its ticks, the CoM height
    moving too, tick for tick; the ZMP reference is compared at the same ticks."""
    n, inst = 3 * N, 12_500
    t = np.arange(n) * inst / 1e6
    com, zmp = sinusoid(t, period_s=1.0, az=4.0)
    com = np.rint(com * 1000) / 1000                           # the log's um
    log = write_log(tmp_path / "w.csv", com, inst, zmp_ref_mm=zmp)
    pz = log_zmp.played_zmp(log, body="point mass")
    tk = playback.ticks(n, N, inst)
    want = multibody_zmp(tk.at(com)[:, None, :], np.array([1.0]), playback.TICK_S)
    assert len(pz.t_s) == len(tk.t) == 300 and pz.valid.all()
    np.testing.assert_allclose(pz.t_s, (T0_US + tk.t_us) / 1e6, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pz.zmp, want, rtol=0, atol=1e-9)
    np.testing.assert_allclose(pz.zmp_ref, tk.at(np.rint(zmp * 1000) / 1000), rtol=0, atol=1e-9)
    s = log_report.summary(log)
    assert s["played_ticks"] == 300 and s["played_gaps"] == 0
    assert s["played_mean_mm"] == pytest.approx(float(np.linalg.norm(want - pz.zmp_ref, axis=1).mean()), abs=1e-9)
    # the firmware's zmp_after of this log is the reference itself: 0 mm; the played one is not
    assert s["err_after_mean_mm"] == 0.0 and s["played_mean_mm"] > 0.2


def test_a_gap_is_not_differenced_across(tmp_path):
    """Records 100..104 lost and the CoM 50 mm further in x after them (as a lost stretch may
    leave it): no tick inside the gap, the tick on each side of it left out (NaN), and every other
    tick's ZMP is the gap-free log's (shifted by the 50 mm after the gap): no spike from the jump."""
    n, inst = 3 * N, 12_500
    t = np.arange(n) * inst / 1e6
    com, _ = sinusoid(t, period_s=1.0)
    com = np.rint(com * 1000) / 1000
    full = log_zmp.played_zmp(write_log(tmp_path / "full.csv", com, inst), body="point mass")
    shifted = com.copy()
    shifted[105:, 0] += 50.0
    keep = [i for i in range(n) if not 100 <= i <= 104]
    log = write_log(tmp_path / "gap.csv", shifted, inst, keep=keep)
    assert log.notes == ["1 gap(s) in the record index (5 record(s) missing between them)"]
    pz = log_zmp.played_zmp(log, body="point mass")
    t_gap0, t_gap1 = (T0_US + 99 * inst) / 1e6, (T0_US + 105 * inst) / 1e6
    assert not np.any((pz.t_s > t_gap0) & (pz.t_s < t_gap1))
    assert pz.runs == 2
    bad = np.flatnonzero(~pz.valid)
    assert len(bad) == 2 and pz.t_s[bad[0]] <= t_gap0 < t_gap1 <= pz.t_s[bad[1]] and bad[1] == bad[0] + 1
    ok = pz.valid
    on_full = np.searchsorted(np.round(full.t_s, 9), np.round(pz.t_s[ok], 9))
    np.testing.assert_allclose(full.t_s[on_full], pz.t_s[ok], atol=1e-12)
    expect = full.zmp[on_full] + np.where(pz.t_s[ok] >= t_gap1, 50.0, 0.0)[:, None] * [1.0, 0.0]
    np.testing.assert_allclose(pz.zmp[ok], expect, rtol=0, atol=1e-9)
    s = log_report.summary(log)
    assert s["played_gaps"] == 1 and s["played_ticks"] == s["played_ticks_all"] - 2
    assert s["played_max_mm"] <= full.error.max() + 50.0 + 1e-9     # the 50 mm shift; no 50 mm / h^2 spike
    text = "\n".join(log_report.format_summary(s))
    assert "over %d servo ticks (2 next to 1 record gap(s) left out)" % s["played_ticks"] in text


def test_polygon_margin_and_the_summary_lines(tmp_path):
    """A square support polygon of half-side 30 mm around the origin at every instant: the played
    ZMP's margin is 30 - max(|x|, |y|) tick for tick; the summary's headline is the played ZMP
    and the firmware's zmp_before / zmp_after are labelled as the planned acceleration's."""
    n, inst = 3 * N, 12_500
    com, zmp = sinusoid(np.arange(n) * inst / 1e6, period_s=1.0, ax=12.0, ay=10.0)
    log = write_log(tmp_path / "w.csv", com, inst)
    sq = np.array([[30.0, 30.0], [-30.0, 30.0], [-30.0, -30.0], [30.0, -30.0]])
    polys = [sq[[2, 0, 3, 1]]] * n                            # any vertex order
    pz = log_zmp.played_zmp(log, polys, body="point mass")
    np.testing.assert_allclose(pz.margin, 30.0 - np.abs(pz.zmp).max(axis=1), atol=1e-9)
    s = log_report.summary(log, polys)
    assert s["played_inside"] == pytest.approx(float((pz.margin > 0).mean()))
    assert s["played_margin_min_mm"] == pytest.approx(float(pz.margin.min()))
    assert 0.5 < s["played_inside"] < 1.0 and s["played_margin_min_mm"] < 0  # x to 24 + 12 w^2 165 / g = 32 mm
    # straight legs (angles 0): every link moves with the hip, so the multi-body headline is the point mass's
    assert s["played_body"] == "multi-body" and s["played_mean_mm"] == pytest.approx(s["pm_mean_mm"], abs=1e-6)
    lines = log_report.format_summary(s)
    assert lines[1].startswith("played ZMP (the trajectory sent to the servos, multi-body): error mean ")
    assert lines[2] == (f"played ZMP inside the support polygon: {100 * s['played_inside']:.1f} % of the ticks, "
                        f"smallest margin {s['played_margin_min_mm']:.2f} mm")
    assert lines[3].startswith("  (from the logged joint angles at the 10 ms servo ticks")
    assert lines[4] == (f"played ZMP, point mass at the logged CoM: error mean {s['pm_mean_mm']:.2f} mm, max "
                        f"{s['pm_max_mm']:.2f} mm; inside {100 * s['pm_inside']:.1f} %, smallest margin "
                        f"{s['pm_margin_min_mm']:.2f} mm")
    assert lines[5].startswith("planned acceleration (the optimizer's criterion), ZMP error before optimization:")
    assert lines[6].startswith("planned acceleration (the optimizer's criterion), ZMP error after optimization:")


def test_a_log_too_short_or_cut_short(tmp_path):
    """One record: no played ZMP (the summary says so); a log cut short (no 'walk done') does not
    hold the last pose: its last tick is left out."""
    com, _ = sinusoid(np.arange(2 * N) * 0.0125)
    one = write_log(tmp_path / "one.csv", com[:1], 12_500, end="link lost")
    assert log_zmp.played_zmp(one) is None and log_zmp.played_zmp(one, body="point mass") is None
    assert "played ZMP: not computed (too few consecutive records)" in log_report.format_summary(log_report.summary(one))
    old = tmp_path / "old.csv"                   # a log of a firmware without the CoM fields
    write_log(old, com, 12_500)
    lines = old.read_text().splitlines()
    cols = lines[[l[:1].isalpha() for l in lines].index(True)].split(",")
    drop = [cols.index(c) for c in ("com_x_um", "com_y_um", "com_z_um")]
    old.write_text("\n".join(l if l.startswith("#") else ",".join(v for k, v in enumerate(l.split(",")) if k not in drop)
                             for l in lines) + "\n")
    legacy = logs.read_log(old)
    assert "com_x_um" not in legacy.columns and log_zmp.played_zmp(legacy) is None
    assert "played ZMP: not computed (the log has no CoM columns)" in log_report.format_summary(log_report.summary(legacy))
    cut = log_zmp.played_zmp(write_log(tmp_path / "cut.csv", com, 12_500, keep=range(50), end="link lost after record 49"),
                          body="point mass")
    assert not cut.valid[-1] and cut.valid[:-1].all()
    assert cut.t_s[-1] <= (T0_US + 49 * 12_500) / 1e6


def test_the_logs_point_mass_zmp_is_near_the_multi_body_played_zmp_on_the_ik_walk(tmp_path):
    """The default gait's plain-IK walk logged as the firmware logs it (the CoM of each instant's
    pose, the final window filled with the final sample): the log's played ZMP (point mass at the
    interpolated CoM) is within 2 mm mean, 5 mm max of marcha.optimize.played's multi-body ZMP of
    the same walk's goals at the same ticks (the links' own accelerations, the CoM of the
    interpolated joints), and its error against the ZMP reference within 1.5 mm of that one."""
    from marcha.gait.params import default_params
    from marcha.model import kinematics as kin
    from marcha.optimize import played
    from marcha.optimize.walks import walk_joints
    d0 = default_params()
    ps = d0.__class__(d0.gait, d0.ga.replace(correct=0))   # plain IK at the cart-table hip
    ref, q, hip = walk_joints(ps, "ik")
    mb = played.played_figures(ref, q, hip)
    n = len(q)
    w = -(-n // N) * N
    com = np.array([kin.com(q[i, :5], q[i, 5:], hip[i]) for i in range(n)])
    com = np.concatenate([com, np.repeat(com[-1:], w - n, axis=0)])
    zr = np.concatenate([ref.zmp[:n], np.repeat(ref.zmp[n - 1:n], w - n, axis=0)])
    log = write_log(tmp_path / "ik.csv", com, playback.sample_period_us(ps.gait), zmp_ref_mm=zr)
    pz = log_zmp.played_zmp(log, body="point mass")
    assert len(pz.t_s) == len(mb.t) and pz.valid.all()
    d = np.linalg.norm(pz.zmp - mb.zmp, axis=1)
    assert d.mean() < 2.0 and d.max() < 5.0, (d.mean(), d.max())
    s = log_report.summary(log)
    assert abs(s["played_mean_mm"] - float(mb.error.mean())) < 1.5


def ik_walk_log(path, keep=None, end="walk done: test", steps=None):
    """The default gait's plain-IK walk (of `steps` steps: default k) logged as the firmware logs it:
    each instant's angles (rounded to bam16) and the CoM of its pose, the final window filled with
    the final sample."""
    from marcha.gait import params as P
    from marcha.gait.params import default_params
    from marcha.model import kinematics as kin
    from marcha.optimize.walks import walk_joints
    d0 = default_params()
    gp = d0.gait if steps is None else P.make("gait", {"k": steps})
    ps = d0.__class__(gp, d0.ga.replace(correct=0))
    ref, q, hip = walk_joints(ps, "ik")
    n = len(q)
    w = -(-n // N) * N
    fill = lambda a: np.concatenate([a, np.repeat(a[-1:], w - n, axis=0)])
    com = fill(np.array([kin.com(q[i, :5], q[i, 5:], hip[i]) for i in range(n)]))
    log = write_log(path, com, playback.sample_period_us(ps.gait), keep=keep, end=end,
                    zmp_ref_mm=fill(ref.zmp[:n]), q_rad=fill(q))
    return log, ref, q, hip


def test_the_logs_multi_body_zmp_is_marcha_optimize_played_on_the_ik_walk(tmp_path):
    """The IK walk's log (angles in bam16, CoM in um): the hips recovered from it are the planned
    ones within 5 um (measured 3.0), and its multi-body played ZMP is marcha.optimize.played's of the unrounded
    walk at the same ticks within 0.3 mm mean, 1.5 mm max (measured 0.19 / 0.74 mm: the bam16 and
    um rounding through the second difference), where the point mass is 1.4 / 4.2 mm off."""
    from marcha.optimize import played
    log, ref, q, hip = ik_walk_log(tmp_path / "ik.csv")
    n = len(q)
    assert np.degrees(np.abs(log.angles_rad()[:n] - q).max()) <= 180.0 / 65536 + 1e-12   # half a bam16
    assert np.abs(log_zmp.hips_mm(log)[:n] - hip).max() < 0.005
    mb = played.played_figures(ref, q, hip)
    pz = log_zmp.played_zmp(log)
    assert pz.body == "multi-body" and len(pz.t_s) == len(mb.t) and pz.valid.all()
    d = np.linalg.norm(pz.zmp - mb.zmp, axis=1)
    pm = np.linalg.norm(log_zmp.played_zmp(log, body="point mass").zmp - mb.zmp, axis=1)
    assert d.mean() < 0.3 and d.max() < 1.5, (d.mean(), d.max())
    assert pm.mean() > 3 * d.mean() and pm.max() > 2 * d.max(), (pm.mean(), pm.max())
    s = log_report.summary(log)
    assert s["played_body"] == "multi-body" and abs(s["played_mean_mm"] - float(mb.error.mean())) < 0.3
    assert s["pm_mean_mm"] == pytest.approx(float(log_zmp.played_zmp(log, body="point mass").error.mean()))


def test_a_gap_is_not_differenced_across_by_the_multi_body_zmp(tmp_path):
    """The IK walk's log with records 100..104 lost: no tick inside the gap, the tick on each side
    of it left out (NaN), every other tick's multi-body ZMP the gap-free log's (the poses around
    a gap are the same; only the second differences that would span it go)."""
    full, *_ = ik_walk_log(tmp_path / "full.csv")
    n = len(full)
    gap, *_ = ik_walk_log(tmp_path / "gap.csv", keep=[i for i in range(n) if not 100 <= i <= 104])
    a, b = log_zmp.played_zmp(full), log_zmp.played_zmp(gap)
    t0, t1 = full.t_s[99], full.t_s[105]
    assert b.runs == 2 and not np.any((b.t_s > t0) & (b.t_s < t1))
    bad = np.flatnonzero(~b.valid)
    assert len(bad) == 2 and b.t_s[bad[0]] <= t0 < t1 <= b.t_s[bad[1]]
    on = np.searchsorted(np.round(a.t_s, 9), np.round(b.t_s, 9))
    np.testing.assert_allclose(a.t_s[on], b.t_s, atol=1e-12)
    ok = b.valid
    np.testing.assert_allclose(b.zmp[ok], a.zmp[on][ok], rtol=0, atol=1e-9)
    assert np.isfinite(a.zmp[on][~ok]).all()                   # the gap-free log has them
    s = log_report.summary(gap)
    assert s["played_body"] == "multi-body" and s["played_gaps"] == 1
    assert s["played_ticks"] == s["played_ticks_all"] - 2


def test_the_sag_feed_forward_is_taken_off_the_logged_goals(tmp_path):
    """[app] sag_ff = 100 in the log's app_c_values: the logged angles are the goals g = q + dq(q)
    (marcha.optimize.sag.compensate of the 2-step IK walk, up to 2.8 deg off the plan); the host's removal
    (marcha.cli.plot.planned_angles_for_log) gives back the planned angles within 0.005 deg (the bam16
    rounding, 0.0027 deg, through the model; measured 0.0033) and, from them, the multi-body played ZMP of the plan (within 0.3 mm mean of the
    unrounded plan's, as without the feed-forward); a late record (flag bit 2) stands as logged;
    sag_ff 0 or no [app] values: the logged angles stand (None)."""
    from marcha.cli.plot import planned_angles_for_log
    from marcha.device.protocol import PROTOCOL
    from marcha.gait import params as P
    from marcha.optimize import played, sag
    log, ref, q, hip = ik_walk_log(tmp_path / "ik.csv", steps=2)
    n, w = len(q), len(log)
    names = [a["name"] for a in PROTOCOL.app_params]
    app = {a["name"]: a["default"] for a in PROTOCOL.app_params}
    app["sag_ff"] = 100
    app["servo_slope"] = 32          # the factory slope (the defaults' 16 halves the offsets)
    fill = lambda a: np.concatenate([a, np.repeat(a[-1:], w - n, axis=0)])
    g = fill(sag.compensate(ref, q, hip, app))
    assert np.degrees(np.abs(g[:n] - q).max()) > 2.0
    gp = ref.params
    meta = {"gait_c_values": " ".join(str(s.to_c(getattr(gp, s.name))) for s in P.SPECS["gait"]),
            "app_c_values": " ".join(str(app[k]) for k in names)}
    log.meta.update(meta)
    for j in range(10):
        log.columns[f"q_bam16_{j}"] = np.rint(g[:, j] / logs.RAD_PER_BAM16).astype(np.int64)
    qp, note = planned_angles_for_log(log)
    assert note.startswith("[app] sag_ff 100 %: the feed-forward's offsets taken off")
    assert np.degrees(np.abs(qp[:n] - q).max()) < 0.005
    assert np.abs(log_zmp.hips_mm(log, qp)[:n] - hip).max() < 0.01
    mb = played.played_figures(ref, q, hip)
    d = np.linalg.norm(log_zmp.played_zmp(log, q_rad=qp).zmp - mb.zmp, axis=1)
    left_on = np.linalg.norm(log_zmp.played_zmp(log).zmp - mb.zmp, axis=1)
    assert d.mean() < 0.3 and d.max() < 1.5 and left_on.max() > 10 * d.max(), (d.mean(), d.max(), left_on.max())
    s = log_report.summary(log, q_rad=qp, q_note=note)
    assert any(l.endswith(f"; {note})") for l in log_report.format_summary(s))
    short = logs.WalkLog(log.path, log.meta, {k: v[:30].copy() for k, v in log.columns.items()}, log.end)
    short.columns["flags"] |= np.where(np.arange(30) == 20, logs.FLAG_PLAN_LATE, 0)
    late, _ = planned_angles_for_log(short)
    np.testing.assert_array_equal(late[20], short.angles_rad()[20])
    np.testing.assert_allclose(late[:20], qp[:20], rtol=0, atol=1e-4)
    log.meta["app_c_values"] = " ".join(str(0 if k == "sag_ff" else app[k]) for k in names)
    assert planned_angles_for_log(log) == (None, None)
    del log.meta["app_c_values"]
    assert planned_angles_for_log(log) == (None, None)
