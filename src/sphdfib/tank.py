"""The tank builder: a body beneath a free surface, from depth, gap ratio and the radiated waves.

A case with a ``[tank]`` section (``case.Tank``) is expanded, before validation, into the fields a
plain case has: the domain (length, depth + headroom, fill_height), bottom and side walls, the
centre of the body and the damping zones (method.md sections 1 and 7). The expansion is a pure
function of the raw case dict, so a resolved case.toml (which holds the tank and what it derived)
expands to itself; a derived field the user also set to another value is an error naming both.

Damping-zone length [method.md section 7]: at least one wavelength of the radiated wave, the body
``clearance`` wavelengths from the zones. The wavelength solves the finite-depth dispersion
relation w^2 = g k tanh(k H_w); in deep water it is 2 pi g / w^2 (11.7 D for KC = 3 at f_osc,
Fr = 0.35).
"""

from __future__ import annotations

import math
from typing import Any


def wavenumber(omega: float, g: float, depth: float) -> float:
    """k of the linear dispersion relation w^2 = g k tanh(k H) (finite depth)."""
    if omega <= 0 or g <= 0 or depth <= 0:
        raise ValueError("omega, g and depth must be positive")
    k_deep = omega * omega / g
    # k tanh(k H) is increasing in k; the root lies between the deep-water k and k_deep / tanh(k_deep H)
    lo, hi = k_deep * (1.0 - 1e-12), k_deep / math.tanh(k_deep * depth) * (1.0 + 1e-9) + 1e-300
    if hi <= lo:
        return k_deep
    # scipy.optimize costs 0.3-0.6 s to import; every case is built through this module, so the
    # import waits until a tank actually needs a wavenumber (the warm start is timed to 1 s).
    from scipy.optimize import brentq

    return brentq(lambda k: g * k * math.tanh(k * depth) - omega * omega, lo, hi, xtol=1e-14, rtol=1e-14)


def wavelength(omega: float, g: float, depth: float) -> float:
    """Radiated wavelength 2 pi / k at angular frequency omega, water depth ``depth``."""
    return 2.0 * math.pi / wavenumber(omega, g, depth)


def standing_wave_period(length: float, depth: float, g: float, mode: int = 1) -> float:
    """Linear period of the standing wave of ``mode`` half wavelengths in a tank: w^2 = g k tanh(k H)."""
    k = mode * math.pi / length
    return 2.0 * math.pi / math.sqrt(g * k * math.tanh(k * depth))


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _gravity(fluid: dict[str, Any]) -> float:
    """|g| of the raw fluid section (froude or gravity), 0 if it has none."""
    fr = fluid.get("froude")
    if fr is not None:
        u, length = fluid.get("reference_velocity", 1.0), fluid.get("reference_length", 1.0)
        if _number(fr) and _number(u) and _number(length) and fr > 0 and length > 0:
            return u * u / (fr * fr * length)
        return float("nan")  # present but unreadable: the fluid model names the field
    g = fluid.get("gravity", (0.0, 0.0))
    try:
        gx, gy = float(g[0]), float(g[1])
    except (TypeError, ValueError, IndexError, KeyError):
        return float("nan")
    if gx != 0.0 or gy >= 0.0:
        return 0.0
    return -gy


def _set(section: dict[str, Any], key: str, value: Any, where: str, source: str = "the tank section") -> None:
    """Set a derived field, refusing a different value the user gave."""
    if key in section and section[key] is not None:
        given = section[key]
        same = (given == value) if not isinstance(value, float) else (
            _number(given) and math.isclose(float(given), value, rel_tol=1e-12, abs_tol=1e-12))
        if isinstance(value, list):
            same = isinstance(given, (list, tuple)) and len(given) == len(value) and all(
                _number(a) and math.isclose(float(a), b, rel_tol=1e-12, abs_tol=1e-12) for a, b in zip(given, value))
        if not same:
            raise ValueError(f"{where}.{key} = {given!r} is derived from {source} (it would be {value!r}): leave it "
                             f"out and set {source} instead")
    section[key] = value


def expand_tank(data: dict[str, Any]) -> dict[str, Any]:
    """The raw case dict with the domain, walls, body centre and damping the [tank] implies.

    Raises ValueError with a message naming the field; leaves type errors of individual fields
    to the models (it skips what it cannot read, and validation then names the field).
    """
    import copy

    from .case import Tank

    tank_raw = data.get("tank")
    if not isinstance(tank_raw, dict):
        return data
    try:
        tank = Tank.model_validate(tank_raw)
    except Exception:  # the Case validation reports tank.<field> with its message
        return data
    data = copy.deepcopy(data)
    fluid = data.get("fluid") if isinstance(data.get("fluid"), dict) else {}
    g = _gravity(fluid)
    if math.isnan(g):
        return data
    if g <= 0.0:
        raise ValueError("tank: a free-surface tank needs gravity in -y (fluid.froude or fluid.gravity = [0, -g])")
    bodies = data.get("bodies") if isinstance(data.get("bodies"), dict) else {}
    name = tank.body
    if name is None:
        if len(bodies) != 1:
            raise ValueError(f"tank.body: name the body to place beneath the surface ({len(bodies)} bodies defined)")
        name = next(iter(bodies))
    if name not in bodies or not isinstance(bodies[name], dict):
        raise ValueError(f"tank.body: no body named {name!r} (bodies: {sorted(bodies)})")
    body = bodies[name]
    shape = body.get("shape", "circle")
    if shape not in ("circle", "rectangle"):
        raise ValueError(f"tank: bodies.{name} must be a circle or a rectangle to be placed from gap_over_diameter")
    if shape == "circle":
        width = height = body.get("diameter")
    else:
        width, height = body.get("width"), body.get("height")
    if not all(_number(v) and v > 0 for v in (width, height)):
        return data  # the body's own validation names the missing or bad size
    width, height = float(width), float(height)
    size = min(width, height)  # the body's size, as in KC = U_m T / D (bodies.py)
    motion = body.get("motion") if isinstance(body.get("motion"), dict) else {}
    excursion_x = excursion_y = 0.0
    wave = None
    if motion.get("type") == "harmonic":
        kc = motion.get("kc")
        u_m = motion.get("max_velocity", fluid.get("reference_velocity", 1.0))
        direction = motion.get("direction", (1.0, 0.0))
        try:
            ex, ey = float(direction[0]), float(direction[1])
        except (TypeError, ValueError, IndexError, KeyError):
            return data
        norm = math.hypot(ex, ey)
        if not (_number(kc) and kc > 0 and _number(u_m) and u_m > 0 and norm > 0):
            return data  # the motion's own validation names the field
        amplitude = kc * size / (2.0 * math.pi)
        period = kc * size / u_m
        excursion_x, excursion_y = amplitude * abs(ex) / norm, amplitude * abs(ey) / norm
        harmonic = tank.wave_harmonic or (1 if kc < 5.0 else 2)
        wave = wavelength(2.0 * math.pi * harmonic / period, g, tank.depth)
    damping_length = tank.damping_length
    if damping_length is None:
        if wave is None:
            raise ValueError("tank.damping_length: give it (the default, one radiated wavelength, needs a body with a "
                             "harmonic motion)")
        damping_length = wave
    clearance = tank.clearance * (wave if wave is not None else damping_length)
    numerics = data.get("numerics") if isinstance(data.get("numerics"), dict) else {}
    dx = numerics.get("spacing") if _number(numerics.get("spacing")) and numerics.get("spacing") > 0 else None
    length = tank.length
    if length is None:
        length = 2.0 * (damping_length + clearance + excursion_x) + width
        # a whole number of spacings: the fluid lattice then ends half a spacing from the right
        # wall, as at the left (a fraction rounded up put the last column 0.6 dx from the wall
        # layer, and its bottom particle was pushed through the wall at KC = 7, D/dx = 8)
        if dx is not None:
            length = math.ceil(length / dx - 1e-9) * dx
    if 2.0 * damping_length >= length:
        raise ValueError(f"tank.length = {length:g} is not longer than its two damping zones "
                         f"(2 x {damping_length:g}): lengthen the tank or shorten tank.damping_length")
    # the still level is the top of the fluid lattice: whole rows of spacing dx (Case.water_depth)
    depth = math.floor(tank.depth / dx + 1e-9) * dx if dx is not None else tank.depth
    headroom = tank.headroom if tank.headroom is not None else 0.5 * tank.depth
    gap = tank.gap_over_diameter * size
    centre_y = depth - gap - (0.5 * height if tank.gap_to == "top" else 0.0)
    centre_x = tank.body_x if tank.body_x is not None else 0.5 * length
    top, bottom = centre_y + 0.5 * height + excursion_y, centre_y - 0.5 * height - excursion_y
    if top > depth:
        raise ValueError(f"tank.gap_over_diameter = {tank.gap_over_diameter:g} with gap_to = '{tank.gap_to}' puts the "
                         f"top of bodies.{name} above the free surface during its motion (at y = {top:g}, the still "
                         f"level is {depth:g})")
    if bottom <= 0.0:
        raise ValueError(f"tank.gap_over_diameter = {tank.gap_over_diameter:g}: bodies.{name} touches or cuts the "
                         f"bottom of a tank {depth:g} deep (its lowest point at y = {bottom:g})")
    domain = data.setdefault("domain", {})
    if not isinstance(domain, dict):
        return data
    _set(domain, "length", float(length), "domain")
    _set(domain, "height", float(tank.depth + headroom), "domain")
    _set(domain, "fill_height", float(tank.depth), "domain")
    if "walls" not in data:
        data["walls"] = {"bottom": {}, "left": {}, "right": {}}
    _set(body, "centre", [float(centre_x), float(centre_y)], f"bodies.{name}")
    if damping_length > 0:
        damping = data.setdefault("damping", {})
        if isinstance(damping, dict):
            _set(damping, "left", float(damping_length), "damping")
            _set(damping, "right", float(damping_length), "damping")
            _set(damping, "strength", float(tank.damping_strength), "damping")
    return data


def harmonic_period(data: dict[str, Any], name: str | None = None) -> tuple[str, float] | None:
    """(body name, period T = KC D / U_m) of the harmonic body ``name`` or of the only one, from a raw
    case dict; None when it cannot be read (the models then name the bad field)."""
    bodies = data.get("bodies") if isinstance(data.get("bodies"), dict) else {}
    fluid = data.get("fluid") if isinstance(data.get("fluid"), dict) else {}
    harmonic = {n: b for n, b in bodies.items() if isinstance(b, dict) and isinstance(b.get("motion"), dict)
                and b["motion"].get("type") == "harmonic"}
    if name is None:
        if len(harmonic) != 1:
            return None
        name = next(iter(harmonic))
    b = harmonic.get(name)
    if b is None:
        return None
    shape = b.get("shape", "circle")
    if shape == "circle":
        size = b.get("diameter")
    elif shape == "rectangle" and _number(b.get("width")) and _number(b.get("height")):
        size = min(b["width"], b["height"])
    else:
        return None
    kc = b["motion"].get("kc")
    u_m = b["motion"].get("max_velocity", fluid.get("reference_velocity", 1.0))
    if not all(_number(v) and v > 0 for v in (size, kc, u_m)):
        return None
    return name, float(kc) * float(size) / float(u_m)


def expand_periods(data: dict[str, Any]) -> dict[str, Any]:
    """time.end = time.periods x T of the harmonic body (output.phases_body or the only one)."""
    import copy

    periods = data["time"]["periods"]
    if not _number(periods) or periods <= 0:
        return data
    output = data.get("output") if isinstance(data.get("output"), dict) else {}
    found = harmonic_period(data, output.get("phases_body"))
    bodies = data.get("bodies") if isinstance(data.get("bodies"), dict) else {}
    if found is None and any(isinstance(b, dict) and isinstance(b.get("motion"), dict)
                             and b["motion"].get("type") == "harmonic" for b in bodies.values()):
        return data  # a harmonic body whose fields do not read: its own validation names them
    if found is None:
        raise ValueError("time.periods: needs one circle or rectangle body with a harmonic motion (or name it in "
                         "output.phases_body); give time.end otherwise")
    data = copy.deepcopy(data)
    _set(data["time"], "end", float(periods) * found[1], "time", source="time.periods")
    return data
