"""``flexfmu design``: sensor design calculations (thesis 3.1-3.3, 4.1, 5.1, 7.1)."""
from __future__ import annotations

import json

from flexfmu._checks import option
from flexfmu.sensing import beam, design_checks

_FIELDS = [
    ("Ls", "gauge / flexible-section length [m]"),
    ("Lc", "rigid rod length, flexible section to motor [m] (design 2)"),
    ("b", "section width [m]"),
    ("d", "section height [m]"),
    ("e", "gauge distance from the neutral axis [m]"),
    ("E", "Young's modulus [Pa]"),
    ("GF", "gauge factor [-]"),
    ("L", "cantilever length [m] (design 1)"),
]


def register(sub) -> None:
    p = sub.add_parser(
        "design",
        help="sensor design numbers: stiffness, hinge location, strain, sensitivity",
        description=(
            "Beam-theory design numbers of a strain-gauge arm (thesis Eqs. 3.2-3.25, 5.1-5.4, 7.1): "
            "second moment of area, tip deflection and slope, hinge location, rotational stiffness, "
            "mean gauge strain (thesis and beam-theory models), bridge sensitivity, and the thesis "
            "cross-checks (Table 4.1 heights, the Sec. 7.1 SNR path, K = 6209). All lengths in metres, "
            "E in pascal, SI throughout. Overrides replace single fields: e is not recomputed when b "
            "or d change, and giving --L turns the arm into a design-1 cantilever."
        ),
    )
    p.add_argument("--sensor", default="design2", choices=sorted(beam.PRESETS),
                   help="geometry preset (Tables 4.1, 4.2); default design2")
    p.add_argument("--json", action="store_true", help="print JSON (keys include stiffness [N m/rad], "
                   "hinge_location [m], sensitivity [V/N])")
    p.add_argument("--excitation", type=option(positive=True, hi=1000.0), default=5.0, help="bridge excitation [V] (default 5)")
    p.add_argument("--force", type=option(lo=-1e4, hi=1e4), default=12.0, help="force at the motor for the table [N] (default 12)")
    p.add_argument("--strain-model", default="thesis", choices=beam.STRAIN_MODELS,
                   help="gauge strain model: thesis (Eq. 3.9/3.12, default), beam (e M/(E I)), "
                        "slope (exact mean of Eq. 3.8)")
    for name, text in _FIELDS:
        p.add_argument(f"--{name}", type=option(nonzero=True) if name == "GF" else option(positive=True), default=None, metavar="VALUE", help=f"override {text}")
    p.set_defaults(func=run)


def _fmt(v, unit="", scale=1.0, digits=4):
    return f"{v * scale:.{digits}g} {unit}".rstrip()


def run(args) -> int:
    overrides = {name: getattr(args, name) for name, _ in _FIELDS}
    d = beam.design(args.sensor, **overrides)
    rep = design_checks.design_report(d, args.excitation, args.force, args.strain_model)
    rep["thesis_checks"] = design_checks.thesis_checks()
    if args.json:
        print(json.dumps(rep, indent=2, sort_keys=True))
        return 0
    F = rep["force"]
    rows = [
        ("sensor", f"{d.name} ({d.kind})"),
        ("Ls, Lc, b, d, e", ", ".join(_fmt(getattr(d, k), "mm", 1e3) for k in ("Ls", "Lc", "b", "d", "e"))),
        ("L", "-" if d.L is None else _fmt(d.L, "mm", 1e3)),
        ("E, GF", f"{_fmt(d.E, 'GPa', 1e-9)}, {d.GF:g}"),
        ("second moment I (3.3)", _fmt(rep["second_moment"], "m^4")),
        ("hinge location x_joint (3.17)", _fmt(rep["hinge_location"], "mm", 1e3)),
        ("lever hinge-motor (3.19)", _fmt(rep["lever"], "mm", 1e3)),
        ("rotational stiffness K (3.20)", _fmt(rep["stiffness"], "N m/rad", 1, 5)),
        (f"tip deflection at {F:g} N", _fmt(rep["tip_deflection"], "mm", 1e3)),
        (f"tip slope at {F:g} N", _fmt(rep["tip_slope"], "rad")),
    ]
    for m, v in rep["strain_per_newton"].items():
        diff = "" if m == "thesis" else f" ({100 * rep['strain_model_difference'][m]:+.2f} % vs thesis)"
        rows.append((f"strain per newton [{m}]", _fmt(v, "1/N") + diff))
    rows += [
        (f"mean strain at {F:g} N [{args.strain_model}]", _fmt(rep["strain_at_force"])),
        (f"|dR/R| at {F:g} N", _fmt(rep["dr_at_force"])),
        (f"sensitivity at {args.excitation:g} V (5.3/5.4)", _fmt(rep["sensitivity"], "mV/N", 1e3)),
        (f"bridge output at {F:g} N", _fmt(rep["output_at_force"], "mV", 1e3)),
    ]
    if rep.get("sensitivity_eq53_as_printed"):
        rows.append(("sensitivity, Eq. 5.3 as printed (4L+Ls)", _fmt(rep["sensitivity_eq53_as_printed"], "mV/N", 1e3)))
    chk = rep["thesis_checks"]
    t41 = chk["table41"]
    rows.append(("--- thesis checks", ""))
    for k in ("tall", "square"):
        r = t41[k]
        rows.append((f"Table 4.1 {k} height", f"Eq. 3.5a {_fmt(r['height_eq35a'], 'mm', 1e3, 3)} vs printed "
                     f"{_fmt(r['height_table'], 'mm', 1e3, 3)} (I x{r['I_ratio']:.2f}: E={_fmt(r['E_needed'], 'GPa', 1e-9, 3)}"
                     f" or {_fmt(r['deflection_needed'], 'mm', 1e3, 3)} or {r['force_needed']:.1f} N)"))
        rows.append((f"Table 4.1 {k}-mini height", f"e=d/2 {_fmt(r['mini_height_e_d2'], 'mm', 1e3, 3)}, e=b/2 "
                     f"{_fmt(r['mini_height_e_b2'], 'mm', 1e3, 3)} vs printed {_fmt(r['mini_height_table'], 'mm', 1e3, 3)}"))
    for c, r in chk["snr"].items():
        rows.append((f"25 dB over -104.8 dB [{c}]", f"dR/R={r['dr']:.3g} -> b={_fmt(r['b'], 'mm', 1e3, 3)}, "
                     f"K={_fmt(r['stiffness'], 'N m/rad', 1, 3)}"))
    k = chk["k6209"]
    rows.append(("K for b=49 mm (3.20)", f"{k['K_b49']:.4g} N m/rad vs printed {k['K_printed']:g}; "
                 f"6209 <=> b=d={_fmt(k['b_square_needed'], 'mm', 1e3, 3)}"))
    dm = chk["damping"]
    rows.append(("damping (5.3)", f"zeta={dm['zeta']:.4f}; thesis c=2 zeta wn m={dm['c_thesis']:.3f}; "
                 f"consistent I=K/wn^2={dm['inertia']:.3g} kg m^2, c={dm['c_consistent']:.4f} N m s/rad"))
    w = max(len(a) for a, _ in rows)
    for a, b in rows:
        print(f"{a:<{w}}  {b}")
    return 0
