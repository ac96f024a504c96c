"""`marcha plan`: CSV + PNGs for the defaults and a user file; a bad file writes nothing."""
import csv

import numpy as np
from click.testing import CliRunner

from marcha.gait import reference as gait
from marcha.gait import human_pose
from marcha.gait import params
from marcha.cli import main
from marcha.cli.plan import CSV_NAME, FLOOR_PNG, JOINTS_PNG, ZMP_PNG

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_plan_defaults_writes_csv_pngs_and_prints_baseline(tmp_path):
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["plan", "--out", str(out)])
    assert r.exit_code == 0, r.output
    for name in (FLOOR_PNG, JOINTS_PNG, ZMP_PNG):
        assert (out / name).read_bytes()[:8] == PNG_MAGIC
    rows = _rows(out / CSV_NAME)
    p = params.GaitParams()
    assert len(rows) == gait.sample_count(p)
    ref = gait.reference(p)
    b = human_pose.baseline(ref)
    np.testing.assert_allclose([float(x["hip_y_mm"]) for x in rows], ref.hip[:, 1], atol=1e-4)
    np.testing.assert_allclose([float(x["q_r3_deg"]) for x in rows], np.degrees(ref.q_right[:, 2]), atol=1e-4)
    np.testing.assert_allclose([float(x["zmp_err_mm"]) for x in rows], b.error, atol=1e-4)
    assert f"mean {b.mean_mm:.2f} mm, max {b.max_mm:.2f} mm" in r.output
    assert f"{100 * b.inside_share:.1f} %" in r.output


def test_plan_user_file(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text("[gait]\nk = 3\nLp = 40.0\nsamples_per_step = 20\n")
    out = tmp_path / "o"
    r = CliRunner().invoke(main, ["plan", "--params", str(f), "--out", str(out)])
    assert r.exit_code == 0, r.output
    rows = _rows(out / CSV_NAME)
    # 0.3 s start at 50 ms = 6 samples, 3 steps of 20, the final instant
    assert len(rows) == 6 + 3 * 20 + 1
    assert float(rows[-1]["foot_r_x_mm"]) == float(rows[-1]["foot_l_x_mm"]) == 40.0   # (k-1) Lp/2
    assert (out / FLOOR_PNG).exists()


def test_plan_bad_file_names_field_value_range_and_writes_nothing(tmp_path):
    out = tmp_path / "never"
    for text, needle in [("[gait]\nTsd = 0.5\n", "gait.Tsd = 0.5 s is not allowed: allowed range 0.3..0.3 s"),
                         ("[gait]\nLp = 500\n", "gait.Lp = 500 mm is not allowed: allowed range 0..120 mm"),
                         ("[gait]\nHc = 222\n", "gait.Hc = 222 mm"),
                         ("[ga]\npop = 99\n", "ga.pop = 99"),
                         ("[gait]\nLq = 1\n", "gait.Lq")]:
        f = tmp_path / "bad.toml"
        f.write_text(text)
        r = CliRunner().invoke(main, ["plan", "--params", str(f), "--out", str(out)])
        assert r.exit_code != 0
        assert needle in r.output, r.output
        assert not out.exists()
    r = CliRunner().invoke(main, ["plan", "--params", str(tmp_path / "missing.toml"), "--out", str(out)])
    assert r.exit_code != 0 and "no such file" in r.output and not out.exists()


def test_plan_unwritable_out_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = CliRunner().invoke(main, ["plan", "--out", str(blocker / "sub")])
    assert r.exit_code != 0 and "cannot write" in r.output
