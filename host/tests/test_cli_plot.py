"""Walk logs: CSV written record by record, read back, summarized and plotted (offline)."""
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from marcha.device import logs, log_report
from marcha.device import log_zmp
from marcha.cli import main
from marcha.device.logs import CsvLog, log_fields


def _records(n=60):
    recs = []
    for i in range(n):
        recs.append({"index": i, "time_us": 20_000 * i, "step": i // 20, "instant": i % 20,
                     "flags": 1 if i % 3 else 2, "zmp_ref_x_um": 1000 * i, "zmp_ref_y_um": 0,
                     "zmp_before_x_um": 1000 * i + 3000, "zmp_before_y_um": 4000,        # 5 mm off
                     "zmp_after_x_um": 1000 * i, "zmp_after_y_um": 1000 * (i % 2),        # 0 or 1 mm off
                     "com_x_um": 1000 * i, "com_y_um": 0, "com_z_um": 170_000,
                     "fitness": 1000 * (i % 2), "generations": 12, "cycles": 1000 + 10 * i,
                     "servo_errors": 0, "q_bam16": [0, 0, -3641, 0, 0, 0, 0, -3641, 0, 0],   # knees -20 deg
                     # protocol 6's state estimate: nothing valid (no sensors)
                     "est_flags": 0x10, "roll_bam16": 0, "pitch_bam16": 0, "zmp_meas_x_um": 0, "zmp_meas_y_um": 0,
                     "foot_force_mn": [0, 0], "foot_cop_10um": [0, 0, 0, 0], "cp_x_um": 0, "cp_y_um": 0,
                     "com_meas_10um": [0, 0, 0]})
    return recs


def _write_log(path: Path, recs, end="walk done", budget=2000):
    log = CsvLog(path, {"port": "test", "budget_cycles": str(budget)})
    for r in recs:
        log.add(r)
    log.close(end)


def test_log_fields_are_the_protocol_log_message():
    assert log_fields()[:4] == ["index", "time_us", "step", "instant"]
    assert set(logs.REQUIRED) <= set(log_fields())


def test_log_roundtrip_and_summary_figures(tmp_path):
    p = tmp_path / "walk.csv"
    _write_log(p, _records())
    log = logs.read_log(p)
    assert len(log) == 60 and log.end == "walk done" and log.meta["port"] == "test" and log.notes == []
    s = log_report.summary(log, budget_cycles=2000)
    assert s["err_before_mean_mm"] == pytest.approx(5.0) and s["err_before_max_mm"] == pytest.approx(5.0)
    assert s["err_after_mean_mm"] == pytest.approx(0.5) and s["err_after_max_mm"] == pytest.approx(1.0)
    assert s["windows"] == 3 and s["steps"] == 2 and s["optimized"] == 40 and s["cycles_max"] == 1590
    assert s["cycles_max_share"] == pytest.approx(1590 / 2000)
    # the window of step 2 (instants 40..59: 20 x 1000 + 10 x 990 cycles) against the step's 20 x 2000
    assert s["window_cycles_max"] == 29_900 and s["window_cycles_step"] == 2
    assert s["window_share"] == pytest.approx(29_900 / 40_000)


def test_measured_zmp_is_placed_at_the_support_foots_planned_sole(tmp_path):
    """LOG's measured ZMP is relative to the support foot's sole point: the host puts it at that foot's
    planned sole point (the logged angles at the hip the logged CoM gives) and compares with the
    reference; a record whose est_flags say it is not valid stays out."""
    recs = _records()
    p0 = tmp_path / "no_sensors.csv"
    _write_log(p0, recs)
    s0 = log_report.summary(logs.read_log(p0))
    assert "meas_mean_mm" not in s0 and "est_records" not in s0          # no sensors: no line about them
    assert not any("measured ZMP" in l for l in log_report.format_summary(s0))
    log0 = logs.read_log(p0)
    soles = log_zmp.planned_soles_mm(log0)
    for i, r in enumerate(recs):
        left = i % 40 >= 20                      # the support foot changes every 20 records
        base = soles[i, 1 if left else 0, :2] * 1000.0
        # the measured ZMP 3 mm ahead of the reference, 4 mm to its left: 5 mm off
        r.update(est_flags=0x01 | 0x02 | 0x04 | (0x08 if left else 0), roll_bam16=182, pitch_bam16=-91,
                 zmp_meas_x_um=int(round(r["zmp_ref_x_um"] + 3000 - base[0])),
                 zmp_meas_y_um=int(round(r["zmp_ref_y_um"] + 4000 - base[1])))
    recs[7]["est_flags"] = 0x01                  # one record without a valid ZMP
    p = tmp_path / "sensors.csv"
    _write_log(p, recs)
    log = logs.read_log(p)
    s = log_report.summary(log)
    assert s["meas_records"] == 59 and s["meas_mean_mm"] == pytest.approx(5.0, abs=0.002)
    assert s["est_roll_max_deg"] == pytest.approx(1.0, abs=0.01) and s["est_pitch_max_deg"] == pytest.approx(0.5, abs=0.01)
    z = log_zmp.measured_zmp(log)
    assert np.isnan(z[7]).all() and z[8] == pytest.approx([8 + 3, 4], abs=0.002)
    text = "\n".join(log_report.format_summary(s))
    assert "measured ZMP (the soles) vs reference: error mean 5.00 mm" in text and "|roll| max 1.00 deg" in text
    files = log_report.plot_log(log, tmp_path / "plots")
    assert sorted(f.name for f in files)[1] == "estimate.png"


def test_summary_counts_the_steps_asked_not_the_planning_windows(tmp_path):
    """A walk of k steps has k + 1 planning windows (the start phase and the stop share them): the
    summary says k steps, from the log's `steps` metadata, and the windows beside it."""
    p = tmp_path / "walk.csv"
    log = CsvLog(p, {"port": "test", "steps": "4"})
    for r in _records():
        log.add({**r, "step": r["step"] * 2})           # steps 0, 2, 4: five windows
    log.close("walk done")
    s = log_report.summary(logs.read_log(p))
    assert s["steps"] == 4 and s["windows"] == 5
    assert log_report.format_summary(s)[0].startswith("records 60 over 4 steps (5 planning windows);")


def test_inside_convex_polygon():
    sq = np.array([[0, 0], [10, 0], [10, 5], [0, 5]], float)
    pts = np.array([[5, 2], [10, 5], [11, 2], [5, -0.1]])
    assert log_zmp.inside_convex(pts, [sq[::-1]] * 4).tolist() == [True, True, False, False]
    assert log_zmp.inside_convex(pts[:1], [None]).tolist() == [False]


def test_plot_writes_four_pngs_and_prints_summary(tmp_path):
    p = tmp_path / "walk.csv"
    _write_log(p, _records())
    r = CliRunner().invoke(main, ["plot", str(p), "--out", str(tmp_path / "png")])
    assert r.exit_code == 0, r.output
    names = sorted(f.name for f in (tmp_path / "png").iterdir())
    assert names == ["cycles.png", "fitness_generations.png", "zmp_error.png", "zmp_floor.png"]
    for f in (tmp_path / "png").iterdir():
        b = f.read_bytes()
        assert b[:8] == b"\x89PNG\r\n\x1a\n" and len(b) > 10_000
    assert "ZMP error before optimization: mean 5.00 mm, max 5.00 mm" in r.output
    assert ("replanning work: worst window 29900 of the 40000 cycles a step has (74.75 %; each step planned while "
            "the one before plays, in slices of at most 2 ms between the 10 ms servo ticks); worst instant 1590") in r.output


def test_cut_log_is_parseable_and_bad_logs_are_rejected(tmp_path):
    p = tmp_path / "cut.csv"
    recs = _records(25)
    del recs[10]
    _write_log(p, recs, end="link lost after record 24 (step 1, instant 4, t = 0.480 s): gone")
    log = logs.read_log(p)
    assert len(log) == 24 and log.end.startswith("link lost after record 24")
    assert log.notes == ["1 gap(s) in the record index (1 record(s) missing between them)"]
    bad = tmp_path / "bad.csv"
    bad.write_text("index,time_us\n0,1\n")
    r = CliRunner().invoke(main, ["plot", str(bad), "--out", str(tmp_path / "x")])
    assert r.exit_code == 1 and "missing column(s) step, instant" in r.output
    bad.write_text(",".join(log_fields()) + "\n" + ",".join(["1"] * (len(log_fields()) - 1)) + "\n")
    r = CliRunner().invoke(main, ["plot", str(bad), "--out", str(tmp_path / "x")])
    assert r.exit_code == 1 and f"{bad}:2: {len(log_fields()) - 1} fields, the header has {len(log_fields())}" in r.output
