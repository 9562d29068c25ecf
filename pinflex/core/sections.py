"""Materials and beam cross-sections.

A :class:`Material` holds the elastic constants and density; a :class:`Section` holds the
geometric properties of a beam's cross-section in its local axes (see
:mod:`pinflex.core.elements.beam`
for the axis convention: ``Iy`` is about local y, ``Iz`` about local z; a rectangle's
``width`` lies along local y, its ``height`` along local z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from pinflex.errors import ConfigError

#: Accepted ranges (SI). Values outside pass no physical check and break the solver
#: (E = 1e-308 underflows to zero-size stiffness, 1e308 overflows): they are refused.
RANGES: dict[str, tuple[float, float]] = {
    "modulus": (1e3, 1e13),      # E, G [Pa]: from gels (kPa) to above diamond (1.2e12)
    "density": (1e-3, 1e6),      # rho [kg/m^3]
    "length": (1e-6, 1e2),       # radius, width, height [m]
    "area": (1e-12, 1e4),        # A [m^2]
    "inertia": (1e-30, 1e8),     # Iy, Iz, J [m^4]
    "factor": (1e-3, 1e12),      # ky, kz [-] (large: shear-rigid, the Euler limit)
}


G_AGREE = 0.05
"""Relative difference within which a material's G and nu, both given, agree: datasheet
values are rounded (aluminium's E = 70 GPa, G = 26 GPa and nu = 0.33 differ by 1.2 %,
steel's 206 GPa, 79.3 GPa and 0.3 by 0.09 %). Beyond it one of them is a mistake (another
material's, or G in GPa), and the analysis cannot tell which: G is used, nu only checked."""


@dataclass(frozen=True)
class Material:
    """An isotropic linear-elastic material.

    Attributes:
        E: Young's modulus [Pa].
        G: shear modulus [Pa].
        rho: density [kg/m^3].
        name: label used in messages.
    """

    E: float
    G: float
    rho: float
    name: str = "material"

    @property
    def nu(self) -> float:
        """Poisson's ratio [-] implied by ``E`` and ``G``."""
        return self.E / (2.0 * self.G) - 1.0

    @staticmethod
    def make(
        E: float,
        rho: float,
        G: float | None = None,
        nu: float | None = None,
        name: str = "material",
    ) -> Material:
        """Build a material from ``E``, ``rho`` and one of ``G`` or ``nu``, validating values.

        Args:
            E: Young's modulus [Pa], > 0.
            rho: density [kg/m^3], > 0.
            G: shear modulus [Pa], > 0 (or give ``nu``).
            nu: Poisson's ratio [-], in (-1, 0.5] (G from it when ``G`` is absent; both
                given must agree within :data:`G_AGREE`).
            name: label used in error messages (e.g. ``"materials.steel"``).

        Raises:
            ConfigError: a value is missing, not a number, zero or negative; G and nu
                that disagree.
        """
        _positive(E, f"{name}.E", "[Pa]", "modulus")
        _positive(rho, f"{name}.rho", "[kg/m^3]", "density")
        if G is None and nu is None:
            raise ConfigError(f"{name}: give G [Pa] or nu [-] (neither is set)")
        G_nu = None
        if nu is not None:
            if (isinstance(nu, bool) or not isinstance(nu, (int, float))
                    or not -1.0 < float(nu) <= 0.5):
                raise ConfigError(f"{name}.nu = {nu!r} is not a Poisson ratio in (-1, 0.5]")
            G_nu = float(E) / (2.0 * (1.0 + float(nu)))
        g = _positive(G_nu if G is None else G, f"{name}.G", "[Pa]", "modulus")
        if G is not None and G_nu is not None and abs(g - G_nu) > G_AGREE * G_nu:
            raise ConfigError(
                f"{name}: G = {g:.6g} Pa and nu = {nu!r} disagree (E / (2 (1 + nu)) "
                f"= {G_nu:.6g} Pa, {100 * abs(g - G_nu) / G_nu:.3g} % apart): give one of them"
            )
        return Material(E=float(E), G=g, rho=float(rho), name=name)


@dataclass(frozen=True)
class Section:
    """Properties of a beam cross-section, in the beam's local axes.

    Attributes:
        A: area [m^2].
        Iy: second moment of area about local y [m^4] (bending in the local x-z plane).
        Iz: second moment of area about local z [m^4] (bending in the local x-y plane).
        J: torsion constant [m^4] (St-Venant; the torsional *inertia* uses Iy + Iz).
        ky: shear-area factor along local y [-] (None: from the shape, Cowper's formula).
        kz: shear-area factor along local z [-].
        shape: "circle", "tube", "rectangle", "explicit" or "mesh" (cut from a mesh).
        dims: the shape's dimensions [m], e.g. (radius,) or (outer, inner) or (width, height).
        source: where the values came from, for reports (e.g. the mesh file and stations,
            ``"flex.toml circle r=0.03"``, ``"collision cylinder r=0.02"``).
    """

    A: float
    Iy: float
    Iz: float
    J: float
    ky: float | None = None
    kz: float | None = None
    shape: str = "explicit"
    dims: tuple[float, ...] = ()
    source: str = ""

    def shear_factors(self, nu: float) -> tuple[float, float]:
        """Shear-area factors (ky, kz) [-], from the shape (Cowper 1966) when not given.

        Args:
            nu: Poisson's ratio of the material [-].
        """
        if self.ky is not None and self.kz is not None:
            return self.ky, self.kz
        if self.shape == "circle":
            k = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)
        elif self.shape == "tube":
            m = self.dims[1] / self.dims[0]
            m2 = (1.0 + m * m) ** 2
            k = 6.0 * (1.0 + nu) * m2 / ((7.0 + 6.0 * nu) * m2 + (20.0 + 12.0 * nu) * m * m)
        elif self.shape == "rectangle":
            k = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)
        else:
            k = 5.0 / 6.0
        return (self.ky if self.ky is not None else k, self.kz if self.kz is not None else k)


def circle(radius: float, where: str = "section") -> Section:
    """Solid circular section of the given radius [m]."""
    r = _positive(radius, f"{where}.radius", "[m]", "length")
    inertia = math.pi * r**4 / 4.0
    return Section(math.pi * r * r, inertia, inertia, 2.0 * inertia, shape="circle", dims=(r,))


def tube(outer_radius: float, inner_radius: float, where: str = "section") -> Section:
    """Circular tube with outer and inner radii [m] (inner < outer)."""
    ro = _positive(outer_radius, f"{where}.outer_radius", "[m]", "length")
    ok = isinstance(inner_radius, (int, float)) and not isinstance(inner_radius, bool)
    ri = float(inner_radius) if ok else math.nan
    if not (0.0 <= ri < ro * (1.0 - 1e-6)):  # NaN fails too
        raise ConfigError(
            f"{where}.inner_radius = {inner_radius!r} must be >= 0 and < outer_radius = {ro}"
        )
    inertia = math.pi * (ro**4 - ri**4) / 4.0
    return Section(
        math.pi * (ro * ro - ri * ri), inertia, inertia, 2.0 * inertia, shape="tube", dims=(ro, ri)
    )


def rectangle(width: float, height: float, where: str = "section") -> Section:
    """Solid rectangle: ``width`` [m] along local y, ``height`` [m] along local z."""
    b = _positive(width, f"{where}.width", "[m]", "length")
    h = _positive(height, f"{where}.height", "[m]", "length")
    long, short = max(b, h), min(b, h)
    J = long * short**3 * (1.0 / 3.0 - 0.21 * short / long * (1.0 - short**4 / (12.0 * long**4)))
    return Section(
        b * h, b * h**3 / 12.0, h * b**3 / 12.0, J, shape="rectangle", dims=(b, h)
    )


def explicit(
    A: float,
    Iy: float,
    Iz: float,
    J: float,
    ky: float | None = None,
    kz: float | None = None,
    where: str = "section",
) -> Section:
    """A section given by its properties [m^2, m^4] and optional shear factors [-]."""
    vals = [_positive(v, f"{where}.{k}", u, r) for k, v, u, r in
            (("A", A, "[m^2]", "area"), ("Iy", Iy, "[m^4]", "inertia"),
             ("Iz", Iz, "[m^4]", "inertia"), ("J", J, "[m^4]", "inertia"))]
    for key, k in (("ky", ky), ("kz", kz)):
        if k is not None:
            _positive(k, f"{where}.{key}", "[-]", "factor")
    return Section(vals[0], vals[1], vals[2], vals[3], ky=ky, kz=kz, shape="explicit")


SHAPES = ("circle", "tube", "rectangle")


def describe(sec: Section, origin: str) -> Section:
    """``sec`` with its :attr:`Section.source`: ``origin`` then the shape and dimensions."""
    names = {"circle": ("r",), "tube": ("ro", "ri"), "rectangle": ("width", "height")}
    if sec.shape in names:
        dims = " ".join(f"{k}={v:.6g}" for k, v in zip(names[sec.shape], sec.dims, strict=False))
        text = f"{origin} {sec.shape} {dims}"
    else:
        text = f"{origin} explicit A Iy Iz J"
    return replace(sec, source=text)


def section_from_dict(spec: dict[str, object], where: str) -> Section:
    """Build a section from a flex.toml table.

    Args:
        spec: ``{"shape": "circle", "radius": ..}``, ``{"shape": "tube", "outer_radius": ..,
            "inner_radius": ..}``, ``{"shape": "rectangle", "width": .., "height": ..}`` or
            explicit ``{"A": .., "Iy": .., "Iz": .., "J": .., "ky": .., "kz": ..}``.
        where: the key path used in error messages, e.g. ``"flex.toml: links.arm.section"``.

    Raises:
        ConfigError: unknown shape, missing or non-positive dimension, unknown key.
    """
    shape = spec.get("shape")
    if shape is None:
        allowed = {"A", "Iy", "Iz", "J", "ky", "kz"}
        _known_keys(spec, allowed, where)
        missing = [k for k in ("A", "Iy", "Iz", "J") if k not in spec]
        if missing:
            raise ConfigError(
                f"{where}: missing {', '.join(missing)} (give shape = "
                f"{' | '.join(SHAPES)} or the explicit values A, Iy, Iz, J)"
            )
        return describe(explicit(
            spec["A"], spec["Iy"], spec["Iz"], spec["J"],  # type: ignore[arg-type]
            spec.get("ky"), spec.get("kz"), where=where,  # type: ignore[arg-type]
        ), _file_of(where))
    needs = {"circle": ("radius",), "tube": ("outer_radius", "inner_radius"),
             "rectangle": ("width", "height")}
    if not isinstance(shape, str) or shape not in needs:
        raise ConfigError(f"{where}.shape = {shape!r} is unknown; valid: {', '.join(SHAPES)}")
    _known_keys(spec, {"shape", *needs[str(shape)], "ky", "kz"}, where)
    for key in needs[str(shape)]:
        if key not in spec:
            raise ConfigError(f"{where}: shape {shape!r} needs {key} [m]")
    args = [spec[k] for k in needs[str(shape)]]
    build = {"circle": circle, "tube": tube, "rectangle": rectangle}[str(shape)]
    sec = build(*args, where=where)  # type: ignore[operator]
    if "ky" in spec or "kz" in spec:
        ky, kz = (None if spec.get(k) is None
                  else _positive(spec[k], f"{where}.{k}", "[-]", "factor")
                  for k in ("ky", "kz"))
        sec = replace(sec, ky=ky if ky is not None else sec.ky,
                      kz=kz if kz is not None else sec.kz)
    return describe(sec, _file_of(where))


def _file_of(where: str) -> str:
    """The file part of a message prefix ``"path/flex.toml: links.x.section"``."""
    head = where.split(": ", 1)[0] if ": " in where else "flex"
    return head.replace("\\", "/").rsplit("/", 1)[-1]


def _known_keys(spec: dict[str, object], allowed: set[str], where: str) -> None:
    unknown = sorted(set(spec) - allowed)
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r}; valid keys: {', '.join(sorted(allowed))}"
        )


def _positive(value: object, where: str, unit: str, kind: str | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} = {value!r} is not a number {unit}")
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ConfigError(f"{where} = {value!r} must be > 0 {unit}")
    if kind is not None:
        lo, hi = RANGES[kind]
        if not lo <= v <= hi:
            raise ConfigError(f"{where} = {value!r} is outside the accepted range "
                              f"{lo:g} to {hi:g} {unit}")
    return v
