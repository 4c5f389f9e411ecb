"""An independent scalar Magic Formula, written for the tests from the printed equations (not
from the package): lateral force and aligning moment in pure side slip. The aligning moment's
B_t and D_t take the form of the TNO MF-Tyre solver (Besselink et al. 2010, eq. A58, A60),
and MF 6.x's trail multiplies Fy0 at zero camber (4.E32).

* MF 5.2: Pacejka, "Tyre and Vehicle Dynamics", 2nd ed. (2006), eq. 4.E1-4.E4, 4.E19-4.E49
  (the book's 4.E25 with the MF 6.1 exponent PKY4, default 2).
* MF 6.1 / 6.2: Pacejka, 3rd ed. (2012) / TNO MF-Tyre 6.1.2 equation manual, eq. 4.E1-4.E4,
  4.E19-4.E49 with the inflation-pressure terms (PPY1-PPY5, PPZ1, PPZ2).

Forces and moments in the file's (book / ISO) signs: for a normal tyre a positive slip angle
gives a negative Fy and a positive (restoring) Mz. All the zeta factors are 1 (no turn slip);
scalars only (math), one function call per point.
"""

from __future__ import annotations

import math

EPS = 1e-12


def _sgn(x):
    return (x > 0) - (x < 0)


def lateral(p: dict, fz: float, alpha: float, gamma: float = 0.0, version: str = "5.2",
            pressure: float | None = None) -> dict:
    """Fy and its intermediate quantities for coefficients ``p`` (upper-case .tir names)."""
    g = lambda k, d=0.0: p.get(k, d)  # noqa: E731
    lam = lambda k: p.get(k, 1.0)  # noqa: E731
    fz = max(fz, 0.0)
    fz0 = g("FNOMIN") * lam("LFZO")  # 4.E1
    dfz = (fz - fz0) / fz0  # 4.E2a
    if version == "5.2":
        dpi = 0.0
    else:
        p0 = g("NOMPRES")
        pi = g("INFLPRES", p0) if pressure is None else pressure
        dpi = (pi - p0) / p0  # 4.E2b
    a_s = math.tan(alpha)  # 4.E3
    g_s = math.sin(gamma)  # 4.E4
    cy = g("PCY1") * lam("LCY")  # 4.E21
    mu_y = (g("PDY1") + g("PDY2") * dfz) * (1 - g("PDY3") * g_s**2) * lam("LMUY")  # 4.E23
    if version != "5.2":
        mu_y *= 1 + g("PPY3") * dpi + g("PPY4") * dpi**2
    dy = mu_y * fz  # 4.E22
    if version == "5.2":
        kya = (g("PKY1") * fz0 * math.sin(g("PKY4", 2.0) * math.atan(
            fz / ((g("PKY2") + g("PKY5") * g_s**2) * fz0))) * (1 - g("PKY3") * abs(g_s))
            * lam("LKY"))
    else:
        kya = (g("PKY1") * fz0 * (1 + g("PPY1") * dpi) * (1 - g("PKY3") * abs(g_s))
               * math.sin(g("PKY4", 2.0) * math.atan(
                   fz / ((g("PKY2") + g("PKY5") * g_s**2) * (1 + g("PPY2") * dpi) * fz0)))
               * lam("LKY"))  # (4.E25)
    by = kya / (cy * dy) if cy * dy != 0 else 0.0  # 4.E26
    if version == "5.2":
        shy = (g("PHY1") + g("PHY2") * dfz) * lam("LHY") + g("PHY3") * g_s * lam("LGAY")
        svy = fz * ((g("PVY1") + g("PVY2") * dfz) * lam("LVY")
                    + (g("PVY3") + g("PVY4") * dfz) * g_s * lam("LGAY")) * lam("LMUY")
        kyg0 = None
    else:
        svyg = fz * (g("PVY3") + g("PVY4") * dfz) * g_s * lam("LKYC") * lam("LMUY")  # 4.E28
        svy = fz * (g("PVY1") + g("PVY2") * dfz) * lam("LVY") * lam("LMUY") + svyg  # 4.E29
        kyg0 = fz * (g("PKY6") + g("PKY7") * dfz) * (1 + g("PPY5") * dpi) * lam("LKYC")  # 4.E30
        shy = ((g("PHY1") + g("PHY2") * dfz) * lam("LHY")
               + (kyg0 * g_s - svyg) / (kya + EPS * _sgn(kya)))  # (4.E27)
    ay = a_s + shy  # 4.E20
    ey = (g("PEY1") + g("PEY2") * dfz) * lam("LEY")
    if version == "5.2":
        ey *= 1 - (g("PEY3") + g("PEY4") * g_s) * _sgn(ay)  # 4.E24
    else:
        ey *= 1 + g("PEY5") * g_s**2 - (g("PEY3") + g("PEY4") * g_s) * _sgn(ay)
    ey = min(ey, 1.0)
    x = by * ay
    fy = dy * math.sin(cy * math.atan(x - ey * (x - math.atan(x)))) + svy  # 4.E19
    return dict(fy=fy, fz0=fz0, dfz=dfz, dpi=dpi, g_s=g_s, by=by, cy=cy, dy=dy, kya=kya,
                shy=shy, svy=svy, mu_y=mu_y, kyg0=kyg0)


def aligning(p: dict, fz: float, alpha: float, gamma: float = 0.0, version: str = "5.2",
             pressure: float | None = None) -> float:
    """Mz0 = −t·Fy0 + Mzr (4.E31-4.E47)."""
    g = lambda k, d=0.0: p.get(k, d)  # noqa: E731
    lam = lambda k: p.get(k, 1.0)  # noqa: E731
    lat = lateral(p, fz, alpha, gamma, version, pressure)
    fz = max(fz, 0.0)
    fz0, dfz, dpi, g_s = lat["fz0"], lat["dfz"], lat["dpi"], lat["g_s"]
    r0 = g("UNLOADED_RADIUS")
    a_s = math.tan(alpha)
    cos_a = math.cos(alpha)  # cos'(alpha) with Vc = Vcx
    sht = g("QHZ1") + g("QHZ2") * dfz + (g("QHZ3") + g("QHZ4") * dfz) * g_s  # 4.E35
    at = a_s + sht  # 4.E34
    # 4.E40/4.E42-43 in the TNO solver's form (Besselink et al. 2010, A58, A60), both versions
    bt = ((g("QBZ1") + g("QBZ2") * dfz + g("QBZ3") * dfz**2)
          * (1 + g("QBZ4") * g_s + g("QBZ5") * abs(g_s)) * lam("LKY") / lam("LMUY"))
    dt = (fz * (r0 / fz0) * (g("QDZ1") + g("QDZ2") * dfz)
          * (1 + g("QDZ3") * g_s + g("QDZ4") * g_s**2) * lam("LTR"))
    if version != "5.2":
        dt *= 1 - g("PPZ1") * dpi
    ct = g("QCZ1")  # 4.E41
    et = ((g("QEZ1") + g("QEZ2") * dfz + g("QEZ3") * dfz**2)
          * (1 + (g("QEZ4") + g("QEZ5") * g_s) * (2 / math.pi) * math.atan(bt * ct * at)))
    et = min(et, 1.0)  # 4.E44
    t0 = dt * math.cos(ct * math.atan(bt * at - et * (bt * at - math.atan(bt * at)))) * cos_a
    kya = lat["kya"]
    shf = lat["shy"] + lat["svy"] / (kya + EPS * _sgn(kya))  # 4.E38
    ar = a_s + shf  # 4.E37
    br = g("QBZ9") * lam("LKY") / lam("LMUY") + g("QBZ10") * lat["by"] * lat["cy"]  # 4.E45
    if version == "5.2":
        dr = (fz * r0 * ((g("QDZ6") + g("QDZ7") * dfz) * lam("LRES")
                         + (g("QDZ8") + g("QDZ9") * dfz) * g_s) * lam("LMUY") * cos_a)
    else:
        dr = (fz * r0 * ((g("QDZ6") + g("QDZ7") * dfz) * lam("LRES")
                         + ((g("QDZ8") + g("QDZ9") * dfz) * (1 + g("PPZ2") * dpi)
                            + (g("QDZ10") + g("QDZ11") * dfz) * abs(g_s)) * g_s * lam("LKZC"))
              * lam("LMUY") * cos_a)  # (4.E47)
    mzr = dr * math.cos(math.atan(br * ar)) * cos_a  # 4.E36 (Cr = 1)
    # 4.E31; MF 6.x: the trail multiplies Fy0 at zero camber (4.E32)
    fy_trail = lat["fy"] if version == "5.2" else lateral(p, fz, alpha, 0.0, version,
                                                          pressure)["fy"]
    return -t0 * fy_trail + mzr
