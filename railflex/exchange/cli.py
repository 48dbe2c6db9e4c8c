"""``railflex import`` and ``railflex export``: FE and multibody file exchange from the shell.

- ``railflex import FILE... --out BODY_FILE [--masters ...] [--modes N] [--frm-nodes ...]``:
  read an FE model (an ``.inp`` deck alone, or solver matrices plus an ``.inp`` mesh; see
  :mod:`railflex.exchange.load`), reduce it (Guyan + free modes + FRMs,
  :func:`railflex.flexbody.reduction.reduce_model`) and save the FlexibleBody (``.npz``).
  Masters and FRM nodes are node ids or node-set names of the deck; masters keep 6 DOFs where
  the model has rotations, else 3; ``--frm-nodes`` entries ``ID[:DIRS]`` (DIRS from x, y, z,
  default z) add a unit-force FRM per direction.
- ``railflex export BODY_OR_MODEL --format inp|sid|fem --out FILE``: a built-in body name, a
  saved body ``.npz``, an ``.inp`` deck or ``module:function``; ``sid``/``fem`` need a body,
  ``inp`` an FE model (for a built-in body name: the FE model the body is reduced from,
  :data:`railflex.flexbody.library.FE_MODELS`).
- ``railflex export VEHICLE --format fmu --out FILE.fmu [--case CASE] [--inputs voltage|force]
  [--communication-step S] [--speed M/S] [--level L] [--seed N] [--duration S]``: a vehicle
  (beam-vehicle, carbody-alone, metro-vehicle) as an FMI 2.0 co-simulation FMU
  (:mod:`railflex.fmi.export`).
- ``railflex export SCENARIO --format mjcf --out DIR [--case C] [--variant V] [--duration S]
  [--set K=V] [--config F]``: a scenario's run as MJCF plus the railflex engine plugin library and
  its data, loadable by any MuJoCo host without railflex (:mod:`railflex.mjcf.plugin_export`,
  :mod:`railflex.scenarios.native_cli`).
"""

from __future__ import annotations

import argparse
import importlib

from railflex.errors import InputError, ModelError

__all__ = ["register", "cmd_import", "cmd_export"]

_DIRS = {"x": 0, "y": 1, "z": 2}


def register(subparsers) -> None:
    p = subparsers.add_parser("import", help="import FE matrices/meshes (CalculiX, Abaqus, OP4, .inp) and reduce to a body",
                              description=cmd_import.__doc__)
    p.add_argument("files", nargs="+", metavar="FILE", help=".inp deck, .sti/.mas/.dof, *STIF*/*MASS*.mtx, .op4")
    p.add_argument("--out", required=True, metavar="BODY_FILE", help="output body file (.npz)")
    p.add_argument("--masters", nargs="*", default=None, metavar="NODE_OR_SET",
                   help="master nodes (ids or node-set names; default: every node)")
    p.add_argument("--modes", type=int, default=10, metavar="N", help="elastic eigenmodes kept (default 10)")
    p.add_argument("--frm-nodes", nargs="*", default=(), metavar="ID[:DIRS]",
                   help="frequency response modes: unit forces at these nodes (DIRS from xyz, default z)")
    p.add_argument("--dof-table", default=None, metavar="FILE", help="DOF table for OP4 / coordinate-format matrices")
    p.add_argument("--damping", type=float, default=0.02, help="modal damping ratio (default 0.02, seed 2.32)")
    p.add_argument("--name", default="", help="body name (default: the deck's)")
    p.set_defaults(func=cmd_import)

    e = subparsers.add_parser("export", help="export a body (SIMPACK SID, MBDyn .fem) or an FE model (.inp)",
                              description=cmd_export.__doc__)
    e.add_argument("source", metavar="BODY_OR_MODEL", help="built-in body name, body .npz, .inp deck or module:function")
    e.add_argument("--format", required=True, choices=("inp", "sid", "fem", "fmu", "mjcf"))
    e.add_argument("--out", required=True, metavar="FILE", help="output file (--format mjcf: a folder)")
    e.add_argument("--modes", type=int, default=20, help="eigenfrequencies requested in the .inp *FREQUENCY step")
    e.add_argument("--dialect", choices=("abaqus", "calculix"), default="abaqus", help=".inp dialect (default abaqus)")
    fmu = e.add_argument_group("--format fmu (VEHICLE: beam-vehicle, carbody-alone, metro-vehicle)")
    fmu.add_argument("--case", default=None, help="plant variant (beam-vehicle: nominal|weakened; carbody-alone: "
                     "bending|torsion; metro-vehicle: nominal|stiff1|stiff2|lowered|load50|load100; default nominal/bending)")
    fmu.add_argument("--inputs", choices=("voltage", "force"), default="voltage",
                     help="actuator voltages (default) or forces (fault cases)")
    fmu.add_argument("--communication-step", type=float, default=1e-3, metavar="S", help="default 1e-3 s")
    fmu.add_argument("--speed", type=float, default=None, metavar="M/S", help="default: the scenario's")
    fmu.add_argument("--level", default=None, help="track level (erri-b176: low|high; default: the scenario's)")
    fmu.add_argument("--seed", type=int, default=1)
    fmu.add_argument("--duration", type=float, default=None, metavar="S",
                     help="length of the synthesised track/forcing (--format mjcf: of the run; default: the "
                     "scenario's)")
    mj = e.add_argument_group("--format mjcf (SCENARIO: beam-vehicle, carbody-alone, metro-straight, metro-curve; "
                              "also uses --case and --duration)")
    importlib.import_module(_MJCF_EXPORT_MODULE).add_case_arguments(mj, with_case=False, with_duration=False)
    mj.add_argument("--cpu", default=None, help="target CPU of the plugin library: an LLVM CPU name (x86-64-v3, ...) "
                    "or host (this CPU's every extension); default: a portable x86-64 baseline")
    e.set_defaults(func=cmd_export)


def _resolve_nodes(model, tokens) -> list[int]:
    ids: list[int] = []
    sets = {k.upper(): v for k, v in model.node_sets.items()}
    for tok in tokens:
        t = str(tok).strip()
        if t.lstrip("-").isdigit():
            ids.append(int(t))
        elif t.upper() in sets:
            ids.extend(int(v) for v in sets[t.upper()])
        else:
            raise InputError(f"node '{t}': expected a node id or one of the node sets {sorted(model.node_sets)}")
    model.node_index(ids)  # validates
    return list(dict.fromkeys(ids))


def cmd_import(args: argparse.Namespace) -> int:
    """Import FE files, reduce them to a flexible body and save it."""
    import numpy as np
    from scipy.sparse.linalg import ArpackError

    from railflex.exchange.load import import_fe_model
    from railflex.exchange.matrices import rotational_nodes, translational_nodes
    from railflex.flexbody.reduction import master_dofs, reduce_model

    model = import_fe_model(args.files, dof_table=args.dof_table, name=args.name)
    masters = None
    rot = set(int(v) for v in rotational_nodes(model))
    trans = set(int(v) for v in translational_nodes(model))
    if args.masters:
        ids = _resolve_nodes(model, args.masters)
        bad = [i for i in ids if i not in trans]
        if bad:
            raise InputError(f"--masters {bad[:10]}: these nodes lack free translations in the imported matrices "
                             "(constrained or unconnected); masters need ux, uy, uz")
    elif len(rot) < model.n_nodes:
        ids = [int(v) for v in model.node_ids if int(v) in trans]  # imported matrices: every free node
    else:
        ids = None
    if ids is not None:
        masters = master_dofs(model, six_dof=[i for i in ids if i in rot], three_dof=[i for i in ids if i not in rot])
    loads = []
    for tok in args.frm_nodes or ():
        node_txt, _, dirs = str(tok).partition(":")
        node = _resolve_nodes(model, [node_txt])
        for d in dirs or "z":
            if d.lower() not in _DIRS:
                raise InputError(f"--frm-nodes '{tok}': directions expected from x, y, z, got '{d}'")
            loads.extend((n, _DIRS[d.lower()]) for n in node)
    if masters is not None:
        off = [n for n, _ in loads if n not in masters]
        if off:
            raise InputError(f"--frm-nodes {sorted(set(off))}: FRM nodes must be among the masters")
    try:
        body = reduce_model(model, masters=masters, n_modes=args.modes, frm_loads=loads, damping_ratio=args.damping,
                            name=args.name or model.name or "imported", source=model.source)
    except (ModelError, np.linalg.LinAlgError, ArpackError) as exc:
        # the matrices read fine but do not make a structure (mechanism, no mass, ill-conditioned, ...)
        raise ModelError(f"import {', '.join(map(str, args.files))}: {exc}") from None
    path = body.save(args.out)
    print(f"{path}: {body.n_modes} modes ({sum(k == 'frm' for k in body.kinds)} FRMs), {body.node_ids.size} nodes, "
          f"mass {body.mass:.6g} kg, f = {', '.join(f'{f:.3f}' for f in body.frequencies_hz[:6])} Hz")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """Export a flexible body or an FE model to another tool's format."""
    if args.format == "fmu":
        return _export_fmu(args)
    if args.format == "mjcf":
        return importlib.import_module(_MJCF_EXPORT_MODULE).export_mjcf_command(args)
    from railflex.exchange.load import load_body_or_model
    from railflex.flexbody.body import FlexibleBody
    from railflex.flexbody.library import FE_MODELS, build_fe_model
    from railflex.flexbody.model import FEModel

    if args.format == "inp" and args.source in FE_MODELS:
        obj = build_fe_model(args.source)  # a built-in body: the FE model it is reduced from
    else:
        obj = load_body_or_model(args.source)
    if args.format in ("sid", "fem"):
        if not isinstance(obj, FlexibleBody):
            raise InputError(f"--format {args.format}: needs a flexible body, '{args.source}' is an FE model "
                             "(reduce it with 'railflex import' first)")
        if args.format == "sid":
            from railflex.exchange.simpack import write_sid

            path = write_sid(obj, args.out)
        else:
            from railflex.exchange.mbdyn import write_mbdyn_fem

            path = write_mbdyn_fem(obj, args.out)
    else:
        if not isinstance(obj, FEModel):
            raise InputError(f"--format inp: needs an FE model (mesh and properties); '{args.source}' is a reduced "
                             "flexible body without elements")
        from railflex.exchange.inp_write import write_inp

        path = write_inp(obj, args.out, n_modes=args.modes, dialect=args.dialect)
    print(f"{path}: written ({args.format})")
    return 0


# ``--format fmu`` is implemented by railflex.fmi (above the scenarios, whose vehicles it
# exports); like the command families of railflex.cli it is bound by module name when used.
_FMU_EXPORT_MODULE = "railflex.fmi.export_command"
_MJCF_EXPORT_MODULE = "railflex.scenarios.native_cli"  # a scenario's run as MJCF + engine plugin


def _export_fmu(args: argparse.Namespace) -> int:
    """``--format fmu``: a vehicle as an FMI 2.0 co-simulation FMU (:mod:`railflex.fmi.export_command`)."""
    return importlib.import_module(_FMU_EXPORT_MODULE).export_fmu(args)
