"""``flexdyn modes``: natural frequencies of a uniform Euler-Bernoulli beam.

Bending frequencies f_k = (beta_k L)^2 / (2 pi L^2) sqrt(EI / rhoA) by assumed modes (``amm``,
exact roots, :mod:`flexdyn.beam.analytic`) or finite elements (``fem``, Hermite cubics,
:mod:`flexdyn.beam.fem`), about the WEAK axis of the section (``props.weak_plane()``); with
``--G`` also the torsion frequencies (GJ, rhoIp of the section). Source: Meirovitch,
*Fundamentals of Vibrations*, ch. 8; S4 (AMM vs FEM natural frequencies).

Examples::

    flexdyn modes --length 0.45 --E 71e9 --rho 2700 --section rect:0.04x0.014 --bc clamped-free
    flexdyn modes --length 1 --EI 100 --rhoA 2 --tip-mass 0.5 --method fem --json out.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from flexdyn.beam.section import BOUNDARY_CONDITIONS, BeamProperties, Material, Section
from flexdyn.errors import FlexdynError, NonPhysicalError, ShapeError


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``modes`` subcommand to ``subparsers`` (func = :func:`run_modes`)."""
    p = subparsers.add_parser(
        "modes", help="natural frequencies of a uniform beam (assumed modes or FEM)",
        description="Natural frequencies of a uniform Euler-Bernoulli beam (SI units). Give "
        "either --E --rho --section or --EI --rhoA.")
    p.add_argument("--length", type=float, default=None, help="beam length L [m] (required)")
    p.add_argument("--E", type=float, default=None, help="Young's modulus [Pa]")
    p.add_argument("--rho", type=float, default=None, help="density [kg/m^3]")
    p.add_argument("--section", default=None,
                   help="cross-section rect:BxH | circle:D | tube:DOxDI [m]")
    p.add_argument("--EI", type=float, default=None, help="bending stiffness [N m^2]")
    p.add_argument("--rhoA", type=float, default=None, help="mass per length [kg/m]")
    p.add_argument("--bc", default="clamped-free",
                   help=f"boundary conditions: {' | '.join(BOUNDARY_CONDITIONS)} "
                        "(default clamped-free)")
    p.add_argument("--G", type=float, default=None,
                   help="shear modulus [Pa]: also report torsion frequencies (needs --section)")
    p.add_argument("--tip-mass", type=float, default=0.0, help="tip mass [kg] (clamped-free)")
    p.add_argument("--tip-inertia", type=float, default=0.0,
                   help="tip rotary inertia about the beam end, bending axis [kg m^2] "
                        "(clamped-free)")
    p.add_argument("--tip-polar-inertia", type=float, default=0.0,
                   help="tip polar inertia about the beam axis for torsion [kg m^2] "
                        "(clamped-free, with --G)")
    p.add_argument("--method", choices=("amm", "fem"), default="amm",
                   help="assumed modes (exact) or finite elements (default amm)")
    p.add_argument("--elements", type=int, default=32, help="FEM elements (default 32)")
    p.add_argument("--n", type=int, default=4, help="number of modes (default 4)")
    p.add_argument("--json", default=None, help="write the results to this JSON file")
    _register_arm_options(p)
    p.set_defaults(func=run_modes)
    return p


def _nonneg(name: str, value: float) -> float:
    if not (value >= 0.0 and math.isfinite(value)):
        raise NonPhysicalError(f"{name}: expected a finite value >= 0, got {value!r}",
                               name=name, expected=">= 0", got=value)
    return value


def _positive(name: str, value: float | None) -> float:
    if value is None:
        raise NonPhysicalError(f"{name}: expected a value, got none", name=name,
                               expected="> 0", got=None)
    if not (value > 0.0 and math.isfinite(value)):
        raise NonPhysicalError(f"{name}: expected a finite value > 0, got {value!r}", name=name,
                               expected="> 0", got=value)
    return value


def beam_from_args(args: argparse.Namespace) -> BeamProperties:
    """BeamProperties from --length and (--E --rho --section) or (--EI --rhoA)."""
    length = _positive("--length", args.length)
    material = [args.E, args.rho, args.section]
    direct = [args.EI, args.rhoA]
    if any(v is not None for v in material) and any(v is not None for v in direct):
        raise NonPhysicalError("beam: expected either --E --rho --section or --EI --rhoA, got "
                               "options of both", name="beam",
                               expected="--E --rho --section | --EI --rhoA", got="both")
    if args.G is not None:
        _positive("--G", args.G)
        if args.section is None:
            raise NonPhysicalError("--G: expected a --section (torsion needs J and Ip), got "
                                   "none", name="--G", expected="--section", got=None)
    if any(v is not None for v in direct):
        return BeamProperties.planar(length, _positive("--EI", args.EI),
                                     _positive("--rhoA", args.rhoA))
    E, rho = _positive("--E", args.E), _positive("--rho", args.rho)
    if args.section is None:
        raise NonPhysicalError("--section: expected rect:BxH | circle:D | tube:DOxDI, got none",
                               name="--section", expected="a section", got=None)
    section = Section.parse(args.section)
    return BeamProperties.from_material(length, Material(E=E, rho=rho, G=args.G), section)


def run_modes(args: argparse.Namespace) -> int:
    """Compute, print and optionally write the frequencies; returns the exit status (0)."""
    if getattr(args, "urdf", None) is not None:
        return run_arm_modes(args)
    import numpy as np

    from flexdyn.beam.analytic import amm_max_modes, check_boundary_condition
    from flexdyn.beam.fem import MAX_FEM_ELEMENTS

    props = beam_from_args(args)
    bc = check_boundary_condition(args.bc)
    if args.n < 1:
        raise ShapeError(f"--n: expected an integer >= 1, got {args.n}", name="--n",
                         expected=">= 1", got=args.n)
    if args.method == "fem" and not 1 <= args.elements <= MAX_FEM_ELEMENTS:
        raise ShapeError(f"--elements: expected an integer in 1..{MAX_FEM_ELEMENTS}, got "
                         f"{args.elements}", name="--elements",
                         expected=f"1..{MAX_FEM_ELEMENTS}", got=args.elements)
    if args.method == "amm" and args.n > amm_max_modes(bc):
        raise ShapeError(f"--n: expected at most {amm_max_modes(bc)} modes for --method amm "
                         f"with {bc} ends (beyond, cosh(beta L) overflows double precision), "
                         f"got {args.n}; use --method fem", name="--n",
                         expected=f"<= {amm_max_modes(bc)}", got=args.n)
    tip_mass = _nonneg("--tip-mass", args.tip_mass)
    tip_inertia = _nonneg("--tip-inertia", args.tip_inertia)
    tip_polar = _nonneg("--tip-polar-inertia", args.tip_polar_inertia)
    if (tip_mass > 0.0 or tip_inertia > 0.0 or tip_polar > 0.0) and bc != "clamped-free":
        raise NonPhysicalError(f"tip body: expected --bc clamped-free, got {bc!r}",
                               name="--bc", expected="clamped-free", got=bc)
    if tip_polar > 0.0 and args.G is None:
        raise NonPhysicalError("--tip-polar-inertia: expected --G (torsion), got none",
                               name="--tip-polar-inertia", expected="--G", got=None)
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise"):
            result, beta_l, torsion = _compute(args, props, bc, tip_mass, tip_inertia,
                                               tip_polar)
    except ShapeError as exc:
        if getattr(exc, "name", None) != "n":
            raise
        raise ShapeError(f"--n: {args.n} modes: expected at most the elastic modes of "
                         f"--elements {args.elements} with {bc} ends ({exc}), got {args.n}; use "
                         f"more --elements", name="--n", expected=getattr(exc, "expected", None),
                         got=args.n) from exc
    except ArithmeticError as exc:
        if isinstance(exc, FlexdynError):
            raise
        raise _unrepresentable(args, str(exc)) from exc
    values = result["frequencies_hz"] + list(result.get("torsion_frequencies_hz", []))
    if not all(math.isfinite(f) and f > 0.0 for f in values):
        raise _unrepresentable(args, f"frequencies {values[:3]} ...")
    _print_table(result, beta_l, torsion)
    _write_json(args, result)
    return 0


def _write_json(args: argparse.Namespace, result: dict[str, Any]) -> None:
    """``--json PATH``: the result table as JSON; a named error when PATH is not writable."""
    if args.json is None:
        return
    try:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    except OSError as exc:
        raise FlexdynError(f"--json: expected a writable path, got {args.json!r} ({exc})",
                           name="--json", expected="writable path", got=args.json) from exc


def _unrepresentable(args: argparse.Namespace, detail: str) -> NonPhysicalError:
    given = ", ".join(f"--{k} {getattr(args, k.replace('-', '_'))!r}" for k in
                      ("length", "E", "rho", "EI", "rhoA", "G", "tip-mass", "tip-inertia")
                      if getattr(args, k.replace("-", "_")) not in (None, 0.0))
    return NonPhysicalError(
        f"--length/material: expected values whose frequencies are finite and > 0 in double "
        f"precision, got {given} ({detail})", name="--length", expected="representable beam",
        got=given)


def _compute(args: argparse.Namespace, props: BeamProperties, bc: str, tip_mass: float,
             tip_inertia: float, tip_polar: float) -> tuple[dict[str, Any], Any, Any]:
    """(result table, beta L or None, torsion frequencies or None) of :func:`run_modes`."""
    from flexdyn.beam.analytic import AnalyticBasis, torsion_frequencies_hz

    plane = props.weak_plane()
    result: dict[str, Any] = {
        "method": args.method, "bc": bc, "n": args.n, "plane": plane,
        "length_m": props.length, "EI_N_m2": props.bending(plane), "rhoA_kg_m": props.rhoA,
        "tip_mass_kg": tip_mass, "tip_inertia_kg_m2": tip_inertia,
    }
    beta_l = None
    if args.method == "amm":
        basis = AnalyticBasis(props, bc, args.n, plane=plane, tip_mass=tip_mass,
                              tip_inertia=tip_inertia)
        freqs = basis.frequencies_hz
        beta_l = basis.beta_l
        result["beta_l"] = beta_l.tolist()
    else:
        from flexdyn.beam import fem

        freqs = fem.beam_frequencies(props, bc, args.elements, args.n, plane=plane,
                                     tip_mass=tip_mass, tip_inertia=tip_inertia)
        result["elements"] = args.elements
    result["frequencies_hz"] = [float(f) for f in freqs]
    torsion = None
    if args.G is not None:
        if bc not in ("clamped-free", "free-free", "clamped-clamped"):
            raise NonPhysicalError(f"torsion (--G): expected --bc clamped-free, free-free or "
                                   f"clamped-clamped, got {bc!r}", name="--bc",
                                   expected="clamped-free | free-free | clamped-clamped", got=bc)
        if args.method == "amm":
            torsion = torsion_frequencies_hz(props, bc, args.n, tip_polar_inertia=tip_polar)
        else:
            from flexdyn.beam import fem

            torsion = fem.torsion_frequencies(props, bc, args.elements, args.n,
                                              tip_polar_inertia=tip_polar)
        result["torsion_frequencies_hz"] = [float(f) for f in torsion]
        result["GJ_N_m2"] = props.GJ
        result["tip_polar_inertia_kg_m2"] = tip_polar
    return result, beta_l, torsion


def _print_table(result: dict[str, Any], beta_l: Any, torsion: Any) -> None:
    out = sys.stdout
    out.write(f"{result['bc']} beam, L = {result['length_m']:g} m, plane {result['plane']}, "
              f"method {result['method']}\n")
    head = f"{'mode':>4}  " + (f"{'beta L':>14}  " if beta_l is not None else "") + \
        f"{'f [Hz]':>14}" + (f"  {'torsion f [Hz]':>14}" if torsion is not None else "")
    out.write(head + "\n")
    for k, f in enumerate(result["frequencies_hz"]):
        row = f"{k + 1:>4}  "
        if beta_l is not None:
            row += f"{beta_l[k]:>14.9f}  "
        row += f"{f:>14.6f}"
        if torsion is not None:
            row += f"  {torsion[k]:>14.6f}"
        out.write(row + "\n")


# ---- serial arm form: flexdyn modes --urdf FILE --q Q1,Q2 [--locked] ----------------------------

_BEAM_ONLY = {"--length": "length", "--E": "E", "--rho": "rho", "--section": "section",
              "--EI": "EI", "--rhoA": "rhoA", "--G": "G"}
_BEAM_ZERO = {"--tip-mass": "tip_mass", "--tip-inertia": "tip_inertia",
              "--tip-polar-inertia": "tip_polar_inertia"}


def _register_arm_options(p: argparse.ArgumentParser) -> None:
    """The options of the serial-arm form (see :func:`run_arm_modes`)."""
    p.add_argument("--urdf", default=None,
                   help="a planar serial arm (URDF path or a name in urdf/) with <flexdyn_beam> "
                        "links: its elastic frequencies at --q (the beam options do not apply)")
    p.add_argument("--q", default=None, help="joint angles Q1,Q2,... [rad] (with --urdf)")
    p.add_argument("--locked", action="store_true",
                   help="with --urdf: joints locked (default: free, the hubs' inertia on them)")


def run_arm_modes(args: argparse.Namespace) -> int:
    """``flexdyn modes --urdf FILE --q Q1,Q2 [--locked] [--n N] [--method amm|fem]
    [--elements E] [--json PATH]``: the elastic natural frequencies [Hz] of a planar serial
    arm with flexible links (:class:`flexdyn.flexarm.FlexArm`, every link with beam data
    flexible, N modes per link, assumed modes with clamped-mass boundary conditions or FEM
    with E elements per link) in a horizontal plane (no gravity), linearised at the joint angles
    Q (:func:`flexdyn.flexarm.frequencies`): joints locked (actuated coordinates held) or free
    (zero torque; the rigid-body modes at 0 Hz are dropped). ``frequencies_hz`` ascending.
    Sources: De Luca & Siciliano (1991), "Closed-form dynamic model of planar multilink
    lightweight robots"; Meirovitch, *Fundamentals of Vibrations*, ch. 8."""
    from flexdyn.errors import UsageError

    for opt, attr in _BEAM_ONLY.items():
        if getattr(args, attr) is not None:
            raise UsageError(f"{opt}: a beam option, expected none with --urdf, got "
                             f"{getattr(args, attr)!r}", name=opt, expected="absent with --urdf",
                             got=getattr(args, attr))
    for opt, attr in _BEAM_ZERO.items():
        if getattr(args, attr):
            raise UsageError(f"{opt}: a beam option, expected none with --urdf, got "
                             f"{getattr(args, attr)!r}", name=opt, expected="absent with --urdf",
                             got=getattr(args, attr))
    if args.bc != "clamped-free":
        raise UsageError(f"--bc: a beam option, expected none with --urdf, got {args.bc!r}",
                         name="--bc", expected="absent with --urdf", got=args.bc)
    if args.q is None:
        raise UsageError("--q: expected the joint angles Q1,Q2,... [rad] with --urdf, got none",
                         name="--q", expected="Q1,Q2,...", got=None)
    try:
        q = [float(x) for x in args.q.split(",")]
    except ValueError:
        raise UsageError(f"--q: expected comma-separated numbers, got {args.q!r}", name="--q",
                         expected="Q1,Q2,...", got=args.q) from None
    if not all(math.isfinite(x) for x in q):
        raise UsageError(f"--q: expected finite numbers, got {args.q!r}", name="--q",
                         expected="finite", got=args.q)
    if not 1 <= args.n <= 8:
        raise ShapeError(f"--n: expected modes per link in 1..8, got {args.n}", name="--n",
                         expected="1..8", got=args.n)
    if args.method == "fem" and args.elements < 1:
        raise ShapeError(f"--elements: expected an integer >= 1, got {args.elements}",
                         name="--elements", expected=">= 1", got=args.elements)
    from flexdyn.flexarm import FlexArm, frequencies, read_skeleton

    sk = read_skeleton(args.urdf)
    if len(q) != sk.n:
        raise UsageError(f"--q: expected {sk.n} joint angles for {sk.name}, got {len(q)}",
                         name="--q", expected=sk.n, got=len(q))
    arm = FlexArm(sk, method=args.method, n_modes=args.n, n_elements=args.elements,
                  gravity=None)
    joints = "locked" if args.locked else "free"
    f = sorted(float(x) for x in frequencies(arm, q, joints=joints, n=None))
    scale = max([abs(x) for x in f] + [1.0])
    if joints == "free":
        f = [x for x in f if abs(x) > 1e-6 * scale]
    result: dict[str, Any] = {
        "urdf": str(sk.urdf_path), "q_rad": q, "joints": joints, "method": args.method,
        "modes_per_link": args.n, "flexible_links": [sk.links[i].name for i in arm.flexible],
        "frequencies_hz": f,
    }
    if args.method == "fem":
        result["elements"] = args.elements
    out = sys.stdout
    out.write(f"{sk.name} at q = {q} rad, joints {joints}, method {args.method}, {args.n} "
              f"modes per flexible link\n{'mode':>4}  {'f [Hz]':>14}\n")
    for k, x in enumerate(f):
        out.write(f"{k + 1:>4}  {x:>14.6f}\n")
    _write_json(args, result)
    return 0
