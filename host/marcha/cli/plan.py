"""`marcha plan`: the gait references on their common time grid, as CSV and PNG plots, and the
baseline the optimizer must beat (the ZMP of the unoptimized pose)."""
from __future__ import annotations

import csv
import io
from pathlib import Path

import click
import numpy as np

from marcha.gait import reference as gait
from marcha.gait import human
from marcha.gait import human_pose
from marcha.gait import params, paramfile

CSV_NAME = "gait_reference.csv"
FLOOR_PNG = "floor.png"
JOINTS_PNG = "joints.png"
ZMP_PNG = "zmp_time.png"
JOINT_LABELS = ("q1 hip roll", "q2 hip pitch", "q3 knee", "q4 ankle pitch")


def reference_csv(ref: gait.GaitRef, base: human_pose.Baseline) -> str:
    """One row per sample: references (mm, mm/s, mm/s^2, deg) and the unoptimized pose's CoM/ZMP."""
    cols = (["n", "t_s", "step", "phase", "support"]
            + [f"hip_{a}_mm" for a in "xyz"] + [f"hip_v{a}_mm_s" for a in "xyz"] + [f"hip_a{a}_mm_s2" for a in "xyz"]
            + [f"foot_r_{a}_mm" for a in "xyz"] + [f"foot_l_{a}_mm" for a in "xyz"]
            + ["zmp_ref_x_mm", "zmp_ref_y_mm", "phase_human_r", "phase_human_l"]
            + [f"q_r{i}_deg" for i in range(1, 6)] + [f"q_l{i}_deg" for i in range(1, 6)]
            + [f"com_{a}_mm" for a in "xyz"] + ["zmp_x_mm", "zmp_y_mm", "zmp_err_mm", "zmp_inside"])
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    qr, ql = np.degrees(ref.q_right), np.degrees(ref.q_left)
    for i in range(len(ref)):
        row = [i, f"{ref.t[i]:.6f}", int(ref.step[i]), int(ref.phase[i]), int(ref.support[i])]
        row += [f"{v:.4f}" for v in (*ref.hip[i], *ref.hip_vel[i], *ref.hip_acc[i], *ref.foot[i, 0], *ref.foot[i, 1],
                                     *ref.zmp[i])]
        row += [f"{v:.6f}" for v in ref.phase_human[i]]
        row += [f"{v:.4f}" for v in (*qr[i], *ql[i], *base.com[i], *base.zmp[i], base.error[i])]
        row.append(int(base.inside[i]))
        w.writerow(row)
    return buf.getvalue()


def _figures(ref: gait.GaitRef, base: human_pose.Baseline) -> dict[str, bytes]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    out = {}
    p = ref.params
    # floor projection
    fig, ax = plt.subplots(figsize=(11, 5))
    seen = set()
    for i in range(len(ref)):
        key = tuple(np.round(ref.poly[i].ravel(), 3))
        if key in seen:
            continue
        seen.add(key)
        single = ref.phase[i] == gait.PHASE_SINGLE
        ax.add_patch(Polygon(ref.poly[i], closed=True, fill=single, alpha=0.10 if single else 0.6,
                             facecolor="tab:gray", edgecolor="tab:gray", lw=0.6 if single else 0.8,
                             ls="-" if single else ":"))
    ax.plot(ref.foot[:, 0, 0], ref.foot[:, 0, 1], color="tab:red", lw=1, label="right foot ref")
    ax.plot(ref.foot[:, 1, 0], ref.foot[:, 1, 1], color="tab:green", lw=1, label="left foot ref")
    ax.plot(ref.hip[:, 0], ref.hip[:, 1], color="tab:blue", lw=1.2, label="hip ref")
    ax.plot(base.com[:, 0], base.com[:, 1], color="tab:cyan", lw=1, ls="--", label="CoM (unoptimized pose)")
    ax.plot(ref.zmp[:, 0], ref.zmp[:, 1], color="black", lw=1.6, label="ZMP reference")
    ax.plot(base.zmp[:, 0], base.zmp[:, 1], color="tab:orange", lw=1, label="ZMP (unoptimized pose)")
    ax.plot(base.zmp[~base.inside, 0], base.zmp[~base.inside, 1], "x", color="tab:orange", ms=3,
            label="ZMP outside the support polygon")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm, forward)")
    ax.set_ylabel("y (mm, left)")
    ax.set_title(f"Floor projection: {p.k} steps, Lp {p.Lp:g} mm, T {p.T:g} s; baseline ZMP error "
                 f"mean {base.mean_mm:.1f} mm, max {base.max_mm:.1f} mm, inside {100 * base.inside_share:.0f} %")
    ax.legend(loc="upper left", fontsize=7, ncol=2, bbox_to_anchor=(0.0, -0.15))
    fig.tight_layout()
    out[FLOOR_PNG] = _png(fig, plt)

    # joint references over one gait cycle (human phase of the right leg), both legs in right-leg signs
    fig, axs = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    steady = (ref.step >= 1) & (ref.step <= p.k - 2)
    order = np.argsort(ref.phase_human[steady, 0])
    pct = 100 * ref.phase_human[steady, 0][order]
    qr = np.degrees(ref.q_right[steady][order])
    ql = -np.degrees(ref.q_left[steady][order])
    h = human.human_angles(ref.phase_human[steady, 0][order])
    for c, a in enumerate(axs.ravel()):
        a.plot(pct, qr[:, c], color="tab:red", label="right (robot q)")
        a.plot(pct, ql[:, c], color="tab:green", ls="--", label="left, sign-flipped (robot q)")
        a.plot(pct, h[:, c] * human.JOINT_SIGN[c], color="gray", lw=0.8,
               label="human curve, spec sign (before scale/offset)")
        a.set_title(JOINT_LABELS[c], fontsize=9)
        a.set_ylabel("deg")
        a.grid(alpha=0.3)
    for a in axs[1]:
        a.set_xlabel("gait cycle of the right leg (%, 0 = right heel strike)")
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("Joint references over the cycle (steady steps)")
    fig.tight_layout()
    out[JOINTS_PNG] = _png(fig, plt)

    # ZMP against time
    fig, axs = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for c, a in enumerate(axs):
        a.plot(ref.t, ref.zmp[:, c], color="black", label="ZMP reference")
        a.plot(ref.t, base.zmp[:, c], color="tab:orange", label="ZMP (unoptimized pose)")
        a.plot(ref.t, ref.hip[:, c], color="tab:blue", lw=0.8, label="hip ref")
        a.set_ylabel(f"{'xy'[c]} (mm)")
        a.grid(alpha=0.3)
    axs[1].set_xlabel("t (s)")
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    out[ZMP_PNG] = _png(fig, plt)
    return out


def _png(fig, plt) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def plan(p: params.GaitParams) -> tuple[gait.GaitRef, human_pose.Baseline, dict[str, bytes]]:
    """Everything `marcha plan` writes, in memory: (reference, baseline, {file name: bytes})."""
    ref = gait.reference(p)
    base = human_pose.baseline(ref)
    files = {CSV_NAME: reference_csv(ref, base).encode()}
    files.update(_figures(ref, base))
    return ref, base, files


@click.command("plan")
@click.option("--params", "params_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="TOML file with [gait] (and [ga]) fields as in data/params.toml; defaults otherwise")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=Path("plan"),
              show_default=True, help="directory for the CSV and the PNGs")
def plan_cmd(params_file: Path | None, out_dir: Path) -> None:
    """Sample the gait references (hip, feet, ZMP, support polygons, joints) and report the baseline:
    the ZMP error of the unoptimized pose (human joints at the reference hip)."""
    try:
        if params_file is not None and not params_file.is_file():
            raise click.ClickException(f"--params {params_file}: no such file")
        ps = paramfile.load_params(params_file)
    except params.ParamError as e:
        raise click.ClickException(f"{params_file}: {e}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise click.ClickException(f"{params_file}: cannot read: {e}") from None
    ref, base, files = plan(ps.gait)          # everything computed before anything is written
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            (out_dir / name).write_bytes(data)
    except OSError as e:
        raise click.ClickException(f"--out {out_dir}: cannot write: {e}") from None
    click.echo(f"{len(ref)} samples at {1000 * gait.sample_period(ps.gait):g} ms "
               f"({ps.gait.k} steps of {ps.gait.T:g} s plus a {ps.gait.Tsd:g} s standing start)")
    click.echo(f"baseline (unoptimized pose): ZMP error mean {base.mean_mm:.2f} mm, max {base.max_mm:.2f} mm; "
               f"ZMP inside the support polygon at {100 * base.inside_share:.1f} % of the instants")
    click.echo(f"wrote {', '.join(str(out_dir / n) for n in files)}")
