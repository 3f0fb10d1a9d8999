"""The thesis' sensor numbers checked against its own equations (thesis 4.1, 5.3, 7.1).

Reports, not physics: each function recomputes a printed number with the
formulas of :mod:`flexfmu.sensing.beam` and shows the consistent value beside
it (``docs/sensor-design.md``; ``flexfmu design``). The beam module's
docstring lists the inconsistencies (a)-(d) these checks measure.
"""
from __future__ import annotations

from flexfmu import _checks
from flexfmu.sensing import beam


def table41_check() -> dict:
    """Table 4.1 heights from the 4 mm at 14 N rule versus the printed ones, and single-change hypotheses."""
    L, F, delta, E = 0.308, 14.0, 0.004, 2.3e9
    out = {}
    for key, b in (("tall", 0.013), ("square", None)):
        d_eq = beam.height_for_deflection(L, F, delta, E, b=b)
        d_tab = beam.THESIS[f"table41_height_{key}"]
        bb = d_tab if b is None else b
        ratio = float(beam.second_moment(bb, d_tab)) / float(beam.second_moment(bb if b is not None else d_eq, d_eq))
        out[key] = {
            "height_eq35a": d_eq, "height_table": d_tab, "I_ratio": ratio,
            # single changes that reproduce the table (delta ~ F L^3 / (E I))
            "E_needed": E / ratio, "deflection_needed": delta / ratio, "force_needed": F * ratio,
            "L_needed": L * ratio ** (1.0 / 3.0),
            "height_with_factor2": beam.height_for_deflection(L, 2 * F, delta, E, b=b),
        }
    for key in ("tall", "square"):
        full = beam.PRESETS[f"design1-{key}"]
        out[key]["mini_height_e_d2"] = beam.mini_height(full, e_rule="d/2")
        out[key]["mini_height_e_b2"] = beam.mini_height(full, e_rule="b/2")
        out[key]["mini_height_table"] = beam.THESIS[f"table41_height_{key}_mini"]
    return out


def _solve_bisect(f, lo, hi, n=200):
    flo = f(lo)
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def k6209_check() -> dict:
    """Eq. 3.20 for the Sec. 7.1 width versus the printed K = 6209 N m/rad, and single-change hypotheses."""
    t = beam.PRESETS["design2"]
    K_t = beam.THESIS["K_required"]
    b49 = beam.THESIS["b_required"]
    b_eq71 = beam.width_for_dr(beam.THESIS["dr_required"], 12.0, t)
    sq = t.replace(b=b49, d=b49, e=b49 / 2)
    return {
        "K_b49": beam.stiffness_for_width(b49, t),
        "K_b_eq71": beam.stiffness_for_width(b_eq71, t),
        "K_printed": K_t,
        "ratio": beam.stiffness_for_width(b49, t) / K_t,
        # single changes reproducing 6209 N m/rad:
        "b_square_needed": t.b * (K_t / beam.rotational_stiffness(t)) ** 0.25,          # b = d
        "d_needed_b49": _solve_bisect(lambda d: beam.rotational_stiffness(sq.replace(d=d)) - K_t, 1e-4, b49),
        "b_needed_d13": t.b * K_t / beam.rotational_stiffness(t),
        "E_needed": sq.E * K_t / beam.rotational_stiffness(sq),
        "Ls_needed": _solve_bisect(lambda x: beam.rotational_stiffness(sq.replace(Ls=x)) - K_t, 1e-3, 1.0),
        "K_Ls_190mm": beam.rotational_stiffness(sq.replace(Ls=0.19)),
        "b_eq71_without_GF": beam.width_for_dr(beam.THESIS["dr_required"], 12.0, t.replace(GF=-1.0)),
    }


def snr_check(excitation: float = 5.0, force: float = 12.0) -> dict:
    """The Sec. 7.1 SNR path in the three conventions of :func:`beam.dr_for_snr`."""
    return {c: beam.design_for_snr(beam.THESIS["snr_db"], beam.THESIS["noise_db"], excitation, force, c)
            for c in beam.SNR_CONVENTIONS}


def strain_model_differences() -> dict:
    """Relative difference of the ``beam`` and ``slope`` strain models to ``thesis``, per preset."""
    out = {}
    for name, d in beam.PRESETS.items():
        th = beam.strain_per_newton(d, "thesis")
        out[name] = {m: beam.strain_per_newton(d, m) / th - 1.0 for m in ("beam", "slope")}
    return out


def thesis_checks() -> dict:
    """Every thesis inconsistency of the module docstring, computed."""
    return {"table41": table41_check(), "k6209": k6209_check(), "snr": snr_check(),
            "damping": beam.thesis_damping(), "strain_models": strain_model_differences()}


def design_report(d: beam.SensorDesign, excitation: float = 5.0, force: float = 12.0,
                  strain_model: str = "thesis") -> dict:
    """All beam.design numbers of one beam.design (used by ``flexfmu beam.design``)."""
    excitation = _checks.scalar("excitation", excitation, positive=True)
    force = _checks.scalar("force", force, positive=True)
    spn = {m: beam.strain_per_newton(d, m) for m in beam.STRAIN_MODELS}
    s = beam.sensitivity(d, excitation, strain_model)
    rep = {
        "sensor": d.name, "kind": d.kind, "parameters": d.as_dict(),
        "excitation": excitation, "force": force, "strain_model": strain_model,
        "second_moment": d.I,
        "hinge_location": beam.hinge_location(d),
        "lever": beam.lever_arm(d),
        "stiffness": beam.rotational_stiffness(d),
        "tip_deflection": float(beam.tip_deflection(force, d)),
        "tip_slope": float(beam.tip_slope(force, d)),
        "strain_per_newton": spn,
        "strain_model_difference": {m: spn[m] / spn["thesis"] - 1.0 for m in ("beam", "slope")},
        "strain_at_force": spn[strain_model] * force,
        "dr_at_force": abs(d.GF) * spn[strain_model] * force,
        "sensitivity": s,
        "sensitivity_by_model": {m: beam.sensitivity(d, excitation, m) for m in beam.STRAIN_MODELS},
        "output_at_force": s * force,
    }
    if d.kind == "cantilever":
        # Eq. 5.3 as printed uses (4L + Ls) where Eq. 3.9 gives (4L - Ls)
        rep["sensitivity_eq53_as_printed"] = s * (4 * d.L + d.Ls) / (4 * d.L - d.Ls) if strain_model == "thesis" else None
    return rep
