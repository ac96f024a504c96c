"""The sources of the docs' generated figures (marcha.codegen.docs): fast, deterministic offline
computations that ``make gen`` writes into the docs (the loader's refusals, a walk's records,
`marcha optimize` on the defaults and on the planned-acceleration set, the gait baselines)."""
from __future__ import annotations

from functools import cache

from marcha.codegen.doc_template import REPO


# ---------------------------------------------------------------- sources: generated (offline, fast)
def _ps_default():
    from marcha.gait.params import default_params
    return default_params()


def upload_errors() -> dict:
    """The loader's one-line refusals of three bad fields, as `marcha upload my.toml` prints them."""
    from marcha.gait import paramfile
    out = {}
    for key, table in (("lp", {"gait": {"Lp": 500.0}}), ("tsd", {"gait": {"Tsd": 0.4}}),
                       ("sps", {"gait": {"samples_per_step": 100}})):
        try:
            paramfile.parse_param_data(table, "my.toml").check_firmware()
            raise AssertionError(f"{table} was accepted")
        except paramfile.ParamFileRejected as e:
            out[key] = str(e)
    return out


def walk_records() -> dict:
    """Records of a 4-step walk on the defaults: the reference grid in whole windows."""
    from marcha.gait import params as P
    from marcha.gait import reference
    ps = _ps_default()
    n = ps.gait.samples_per_step
    g4 = P.make("gait", {**{s.name: getattr(ps.gait, s.name) for s in P.SPECS["gait"]}, "k": 4})
    total = reference.sample_count(g4)
    period_ms = 1000.0 * ps.gait.T / n
    spec = next(s for s in P.SPECS["gait"] if s.name == "samples_per_step")
    return {"steps": 4, "sps": n, "records": -(-total // n) * n, "period_ms": period_ms,
            "fw_max": int(spec.firmware_max), "max": int(spec.max)}


@cache
def optimize_run(overrides: tuple = ()) -> dict:
    """`marcha optimize`'s figures (before / after / smoothed) for the defaults with overrides:
    ((group, field, value), ...), or (("file", path),)."""
    from marcha.gait import paramfile
    from marcha.optimize import gait_run
    d: dict = {"gait": {}, "ga": {}}
    for o in overrides:
        if o[0] == "file":
            import tomllib
            for g, t in tomllib.loads((REPO / o[1]).read_text(encoding="utf-8")).items():
                d.setdefault(g, {}).update(t)
        else:
            d[o[0]][o[1]] = o[2]
    ps = paramfile.parse_param_data(d, "overrides").params
    return gait_run.optimize_report(ps)


_FIGS = ("zmp_mean_mm", "zmp_max_mm", "inside_pct", "margin_min_mm", "foot_mean_mm", "foot_max_mm",
         "tilt_mean_deg", "tilt_max_deg", "jump_max_deg", "evals_mean", "evals_max")


def current_figures() -> dict:
    """`marcha optimize` on the defaults (one run, about a second): the figures docs/optimizer.md
    and docs/performance.md quote of the current defaults."""
    cur = optimize_run()
    v = {"n": cur["after"]["instants"], "k": cur["params"].gait.k, "sps": cur["params"].gait.samples_per_step}
    v.update({f"cur_{f}": cur["after"][f] for f in _FIGS})
    return v


def optimizer_figures() -> dict:
    """The planned-acceleration set and its variants (about ten `marcha optimize` runs: a slow region,
    `make doc-tables`)."""
    from marcha.optimize.ga_setup import PLANNED as planned   # docs/records/optimizer.md's table overrides it
    PLANNED = tuple(("ga", k, v) for k, v in planned.items())
    base = optimize_run(PLANNED)
    v = current_figures()
    for key, ov in (("faith", (("file", "docs/optimizer/faithful.toml"),)),
                    ("prev", PLANNED + (("ga", "W", 0.5), ("ga", "w_tilt", 0.0), ("ga", "track", 0.0),
                                        ("ga", "max_step", 0.0))),
                    ("nolim", PLANNED + (("ga", "max_step", 0.0),)),
                    ("spec", PLANNED + (("gait", "hip_mode", 0),)),
                    ("def", PLANNED)):
        s = optimize_run(ov)["after"]
        for f in _FIGS:
            v[f"{key}_{f}"] = s[f]
    sm = base["smoothed"]
    for f in ("zmp_mean_mm", "zmp_max_mm", "inside_pct", "margin_min_mm", "foot_mean_mm", "foot_max_mm",
              "tilt_mean_deg", "tilt_max_deg", "jump_max_deg"):
        v[f"sm_{f}"] = sm[f]
    b = base["before"]
    v.update(before_zmp_mean_mm=b["zmp_mean_mm"], before_inside_pct=b["inside_pct"],
             harmonics=base["params"].ga.harmonics, evals_ratio=v["prev_evals_mean"] / v["def_evals_mean"])
    for i, seed in enumerate((1, 2, 3)):
        s = optimize_run(PLANNED + (("ga", "seed", seed),))["after"]
        v[f"seed{i}_tilt"], v[f"seed{i}_zmp"] = s["tilt_max_deg"], s["zmp_mean_mm"]
        v[f"seed{i}_inside"], v[f"seed{i}_foot"] = s["inside_pct"], s["foot_mean_mm"]
        v[f"seed{i}_step"] = s["jump_max_deg"]
    v["seed"] = base["params"].ga.seed
    v["seed_foot_max"] = max(v["def_foot_mean_mm"], *(v[f"seed{i}_foot"] for i in range(3)))
    v["seed_step_max"] = max(v["def_jump_max_deg"], *(v[f"seed{i}_step"] for i in range(3)))
    v["seed_inside_min"] = min(v["def_inside_pct"], *(v[f"seed{i}_inside"] for i in range(3)))
    return v


@cache
def gait_baselines() -> dict:
    """`marcha plan`'s baseline (the unoptimized pose's ZMP) on the spec's walk and the cart-table hip."""
    from marcha.gait import reference
    from marcha.gait import human_pose
    from marcha.gait.params import GaitParams
    d = GaitParams()
    out = {}
    spec = d.replace(hip_mode=0, samples_per_step=50, Ep=20.0, Zy=0.0, Zx=0.0)     # the spec's walk: its ZMP, its hip
    for key, p in (("s", spec), ("c", d.replace(hip_mode=1)), ("c14", d.replace(hip_mode=1, Dcp=1.4))):
        b = human_pose.baseline(reference.reference(p))
        out.update({f"{key}_mean": b.mean_mm, f"{key}_max": float(b.error.max()),
                    f"{key}_in": 100.0 * float(b.inside.mean())})
        if key == "c":
            out["com_behind"] = float((reference.reference(p).hip[:, 0] - b.com[:, 0]).mean())
    # the cart-table ZMP of the spec's hip taken as the CoM, with the spec's acceleration, against the ZMP reference
    import numpy as np
    from marcha.model.robot import ROBOT
    r = reference.reference(spec)
    z = r.hip[:, 2] / (r.hip_acc[:, 2] + ROBOT.g_mm_s2)
    out["s_hipzmp"] = float(np.linalg.norm(r.hip[:, :2] - z[:, None] * r.hip_acc[:, :2] - r.zmp, axis=1).max())
    out["dcp"] = d.Dcp
    return out


@cache
def gait_figures() -> dict:
    """docs/gait.md's figures of the defaults (the Python reference, a fraction of a second): the grid,
    the reach rule's bounds, the joint map's ranges, the cart-table kernels, the rest shifts."""
    import numpy as np
    from marcha.gait import params as P
    from marcha.gait import reference as R
    from marcha.gait import human_pose
    d = P.GaitParams()
    out: dict = {"N": d.samples_per_step, "cycle": 2 * d.samples_per_step, "dt_ms": 1000.0 * R.sample_period(d),
                 "Zc": d.Zc, "Zy": d.Zy, "Zx": d.Zx}
    r = P.REACH
    c = {s.c_name: s.to_c(getattr(d, s.name)) for s in P.SPECS["gait"]}
    hc = P.gait_rule_limits(dict(c, hc_um=0))
    ep = P.gait_rule_limits(dict(c, ep_um=10 ** 7))
    out.update(drop=r.hip_pitch_drop_um / 1000, half=r.hip_half_width_um / 1000, ankle=r.ankle_height_um / 1000,
               rmin=r.reach_min_um / 1000, rmax=r.reach_max_um / 1000,
               legs=(r.hip_pitch_drop_um + r.ankle_height_um) / 1000, hc_lo=hc[3] / 1000, hc_hi=hc[4] / 1000,
               ep_hi=ep[4] / 1000, peak=(r.reach_max_um + r.hip_pitch_drop_um + r.ankle_height_um) / 1000)
    ref = R.reference(d)
    q = np.degrees(ref.q_right)
    for j in range(4):
        out[f"s{j + 1}"] = getattr(d, f"map_scale_q{j + 1}")
        out[f"o{j + 1}"] = getattr(d, f"map_offset_q{j + 1}")
        out[f"lo{j + 1}"], out[f"hi{j + 1}"] = float(q[:, j].min()), float(q[:, j].max())
    out["flat"] = float(np.abs(q[:, 1] + q[:, 2] + q[:, 3]).max())
    for key, p in (("k", d), ("k50", d.replace(samples_per_step=50)), ("k100", d.replace(samples_per_step=100)),
                   ("k40", d.replace(k=4, T=1.2, Tss=0.84, Tsd=0.36, samples_per_step=30, Zc=120.0)),
                   ("kmin", d.replace(T=0.5, Tss=0.35, Tsd=0.15, samples_per_step=160, Zc=100.0))):
        out[f"{key}_r"], out[f"{key}_K"] = R.cart_table_kernel(p)
        out[f"{key}_dt"] = 1000.0 * R.sample_period(p)
    norest = R.reference(d, rest=False)
    out["v0x"], out["v0y"] = (float(v) for v in norest.hip_vel[0, :2])
    s0 = R.start_samples(d)
    zmp = np.array([R.instant_at(d, *R.locate_sample(d, n)).zmp for n in range(len(ref))])
    a_s, _ = R.rest_shift(d, zmp)
    out.update(ax=float(a_s[0]), ay=float(a_s[1]), zpeak=float(ref.zmp[:s0 + 1, 1].max()), zfoot=float(ref.zmp[s0, 1]),
               vend=float(np.abs(ref.hip_vel[[0, -1], :2]).max()))
    b = human_pose.baseline(ref)
    out.update(b_mean=b.mean_mm, b_max=b.max_mm, b_in=100.0 * b.inside_share)
    return out


@cache
def model_figures() -> dict:
    """docs/model.md's zero-pose figures (marcha.model.kinematics on data/robot.toml)."""
    import numpy as np
    from marcha.model import kinematics as m
    from marcha.model.robot import ROBOT
    z = np.zeros(5)
    sole = m.sole_point(m.RIGHT, z)
    ax = m.joint_axes(m.RIGHT, z)
    c = m.com(z, z)
    return {"sx": sole[0], "sy": abs(sole[1]), "sz": sole[2], "a1y": ax[0][1][1], "a2z": ax[1][1][2],
            "a3x": ax[2][1][0], "a3y": ax[2][1][1], "a3z": ax[2][1][2], "a4z": ax[3][1][2],
            "mass": ROBOT.total_mass_g, "cx": c[0], "cz": c[2]}


def param_record() -> dict:
    """lib/param_store's record as the firmware stores the defaults: the values of each group (the
    parameter specs of gait and GA, protocol.toml's app entries), the record's bytes from the store's
    layout (param_store.h: header, 4 bytes a value, trailer), its slot size and the Teensy's EEPROM."""
    import re
    import tomllib
    from marcha.gait.params import SPECS
    h = (REPO / "lib/param_store/include/param_store.h").read_text(encoding="utf-8")
    fw = (REPO / "firmware/fw_config.h").read_text(encoding="utf-8")

    def define(text: str, name: str) -> int:
        expr = re.search(rf"^#define {name} (.+?)(?:/\*.*)?$", text, re.M).group(1)
        expr = re.sub(r"\b(PS_\w+)\b", lambda m: str(define(h, m.group(1))), expr)
        return int(eval(re.sub(r"(\d+)u\b", r"\1", expr), {"__builtins__": {}}))   # the header's integer arithmetic

    app = len(tomllib.loads((REPO / "host/marcha/data/protocol.toml").read_text(encoding="utf-8"))["app_param"])
    n = {"gait": len(SPECS["gait"]), "ga": len(SPECS["ga"]), "app": app}
    size = define(h, "PS_HEADER_SIZE") + 4 * sum(n.values()) + define(h, "PS_TRAILER_SIZE")
    return {**n, "bytes": size, "slot": define(h, "PS_SLOT_SIZE"), "eeprom": define(fw, "FW_EEPROM_SIZE"),
            "layout": define(h, "PS_LAYOUT_VERSION")}


def chip_time_figures() -> dict:
    """The per-operation figures of the on-chip planner proxy (marcha.optimize.chip_time) that the gait
    search's window check uses, as docs/search.md quotes them."""
    from marcha.optimize import chip_time as C
    return {"eval_us": C.EVAL_S * 1e6, "instant_ms": C.INSTANT_S * 1e3, "slice_ms": C.SMOOTH_SLICE_S * 1e3,
            "sag_ms": C.SAG_SLICE_S * 1e3, "sag_batch": C.SAG_BATCH, "pose_ms": C.CORRECT_POSE_S * 1e3}
