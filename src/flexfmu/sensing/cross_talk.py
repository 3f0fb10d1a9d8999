"""What the half bridge of an arm reads when the section also bends across the plane of
thrust (lead-lag) or carries an axial force: the cross-talk of thesis 7.3.3's tilted
thrust, by the Euler-Bernoulli beam model of :mod:`flexfmu.sensing.beam`.

Section (design 2, thesis 3.1, 4.1): width ``b`` across the arm (the lead-lag direction,
body e_t), height ``d`` in the plane of thrust, one gauge on the top and one on the bottom
face at ``e`` from the flap neutral axis, each 11 mm wide (Fig. 4.1) across the 13 mm face.

Strains along the arm at a point (z, y) of the section (z up, y toward +e_t):

* flap moment M_f (tip up): eps = eps_f z / e with eps_f = ``beam.moment_to_strain(M_f)``,
  the strain the library's sensor chain gives the gauges (sign of :mod:`flexfmu.sensing.gauge`:
  +eps_f on the top gauge, -eps_f on the bottom);
* lead-lag moment M_l (tip toward +e_t): eps = -eps_l y / e with eps_l =
  ``beam.moment_to_strain(M_l) * I_flap / I_lag`` (the same beam formula about the other
  principal axis: strain ~ M y / (E I_lag); I from Eq. 3.3);
* axial force N (along the arm, tension > 0): eps = N / (E b d), uniform.

A gauge reads the mean strain over its area; each term is linear in y, so the mean is the
value at the gauge's centre. Shear from a sideways force is zero at the top and bottom faces
of a rectangular section and a gauge along the arm does not read it. Each gauge's
resistance change is GF eps (Eq. 5.1) with its own gauge factor; the exact half bridge
(:func:`flexfmu.sensing.bridge.bridge_output`) then cancels a strain the two gauges share
(both resistances change in the same proportion: rb / (rt + rb) is unchanged), whatever
their base resistances; on top of the flap's differential strain it leaves only a second-order
term (0.006 % of the hover's reading for a 5 N axial force, 0.03 % for both gauges 1 mm off
centre under M_lag = M_flap). So an ideally placed pair reads no lead-lag bending and no
axial force to first order; what leaks is

* a lateral offset of the top gauge against the bottom one (dy = y_top - y_bottom): a
  differential lead-lag strain, cross-talk dy / (2 e) I_f / I_l per unit M_l / M_f;
* a rotation theta of the gauge pair about the arm axis (y_top = -y_bottom = e sin theta):
  tan(theta) I_f / I_l per unit M_l / M_f;
* a gauge-factor mismatch (GF_top / GF_bottom != 1) times the strain the gauges share
  (a common lateral offset under lead-lag bending, an axial force).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexfmu import _checks
from flexfmu.sensing import beam
from flexfmu.sensing.bridge import ReadoutParams, bridge_output

#: gauge width across the face (thesis Fig. 4.1: 5 loops of a 1 mm strip, 11 mm) [m]
GAUGE_WIDTH = 0.011


@dataclass(frozen=True)
class Placement:
    """Where the two gauges sit on the section and how alike they are."""

    y_offset: float = 0.0       # both gauges' centres off the section's centre line, toward +e_t [m]
    dy: float = 0.0             # top gauge's centre minus the bottom one's, across the arm [m]
    rotation: float = 0.0       # the pair turned about the arm axis [rad]
    gf_mismatch: float = 0.0    # GF_top / GF_bottom - 1 [-] (each GF = GF (1 +- mismatch / 2))

    def __post_init__(self):
        for k in ("y_offset", "dy", "rotation", "gf_mismatch"):
            _checks.scalar(k, getattr(self, k))


def gauge_strains(moment_flap, moment_lag=0.0, axial_force=0.0, placement: Placement = Placement(),
                  design: beam.SensorDesign | None = None, strain_model: str = "thesis"):
    """Mean strain [-] of the top and the bottom gauge (module docstring)."""
    des = beam.design("design2") if design is None else design
    e = des.e
    I_f = float(beam.second_moment(des.b, des.d))
    I_l = float(beam.second_moment(des.d, des.b))
    eps_f = beam.moment_to_strain(moment_flap, des, strain_model)
    eps_l = beam.moment_to_strain(moment_lag, des, strain_model) * (I_f / I_l)
    eps_n = _checks.array("axial_force", axial_force) / (des.E * des.b * des.d)
    c, s = math.cos(placement.rotation), math.sin(placement.rotation)
    z_t, y_t = e * c, e * s + placement.y_offset + placement.dy / 2
    z_b, y_b = -e * c, -e * s + placement.y_offset - placement.dy / 2
    top = eps_f * z_t / e - eps_l * y_t / e + eps_n
    bottom = eps_f * z_b / e - eps_l * y_b / e + eps_n
    return top, bottom


def bridge_voltage(moment_flap, moment_lag=0.0, axial_force=0.0, placement: Placement = Placement(),
                   design: beam.SensorDesign | None = None, readout: ReadoutParams | None = None,
                   strain_model: str = "thesis"):
    """Noiseless half-bridge output [V] of an arm under flap and lead-lag bending and an axial
    force (gauges of ``placement``; the exact bridge of ``readout``, default the thesis' 5 V)."""
    des = beam.design("design2") if design is None else design
    ro = ReadoutParams() if readout is None else readout
    top, bottom = gauge_strains(moment_flap, moment_lag, axial_force, placement, des, strain_model)
    gt = des.GF * (1 + placement.gf_mismatch / 2)
    gb = des.GF * (1 - placement.gf_mismatch / 2)
    return bridge_output(np.asarray(gt * top), np.asarray(gb * bottom), ro)


def cross_talk(moment_flap, moment_lag=0.0, axial_force=0.0, placement: Placement = Placement(),
               design: beam.SensorDesign | None = None, readout: ReadoutParams | None = None,
               reference_moment: float | None = None) -> float:
    """Error of the bridge voltage [%] that the lead-lag moment and the axial force add to the
    flap reading: 100 (V(M_f, M_l, N) - V(M_f, 0, 0)) / V(M_ref, 0, 0), with M_ref the flap
    moment itself (None) or a fixed reference (e.g. the hover's, so that a reading near zero
    does not blow the per cent up)."""
    v = bridge_voltage(moment_flap, moment_lag, axial_force, placement, design, readout)
    v0 = bridge_voltage(moment_flap, 0.0, 0.0, placement, design, readout)
    m_ref = moment_flap if reference_moment is None else reference_moment
    vr = bridge_voltage(m_ref, 0.0, 0.0, placement, design, readout)
    return float(100.0 * (v - v0) / vr)
