"""A railflex vehicle as a MuJoCo model file plus an engine plugin: ``export_mjcf``.

:func:`export_mjcf` writes, for a :class:`~railflex.mjcf.native.NativeModel` (a vehicle with
its force elements, track input and compiled controller), a folder that a MuJoCo user loads
without railflex::

    vehicle.xml          the MuJoCo model (the vehicle's MJCF, ``nuserdata``, a ``start``
                         keyframe at the settled initial state, the plugin instance and a
                         plugin sensor with the floor points' accelerations)
    librailflex_vehicle.so   the engine plugin (passive forces + sensor)
    vehicle.rfdata       its data: every table, state and controller array of the run
    manifest.json        time step, steps tabulated, floor points, sensor layout, how to run
    plugin/              the C source and the generated header the library was built from

and in a fresh process::

    import mujoco
    mujoco.mj_loadPluginLibrary("DIR/librailflex_vehicle.so")
    m = mujoco.MjModel.from_xml_path("DIR/vehicle.xml")
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_step(m, d)          # railflex's dynamics; d.sensordata: floor accelerations

How the plugin gets railflex's forces without a second implementation: the native step's
numba kernels (:mod:`railflex.mjcf.native`: the callback core; the wheel-rail contact's and
the controllers' ``cfunc`` s, whatever the model uses) are emitted by LLVM as position-
independent object files and linked with the small C shim ``plugin/railflex_plugin.c``
(registration, data mapping, relocation). Their data -- the native context, which holds raw
addresses -- is written with a relocation table: every address in it (an array, a kernel
function, an ``mjData`` field offset) is recorded, and the plugin patches it when it maps the
file (privately, copy-on-write) into each ``mjData``. State is therefore per ``mjData``: many
``mjData`` of one exported model run independently (threads, ``mujoco.rollout``).

Limits: the library's machine code targets a portable x86-64 baseline (:data:`DEFAULT_CPU`;
``cpu="host"``: this machine's CPU with all its vector extensions) and the MuJoCo release it
was compiled against (it links ``libmujoco`` by soname; another release refuses to load it); the track
input and point forces are tabulated for ``duration`` (past it the last row is held and a flag
set, as in the native step); a C compiler (``cc``, or ``$CC``) is needed to export.

Public names: :func:`export_mjcf`, :class:`ExportedModel`, :data:`DATA_FIELDS`.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numba
import numpy as np
from numba import types

import railflex.numba_cache  # noqa: F401  (numba's disk cache: fresh after any railflex kernel change)
from railflex.compiled import address_f64, address_i64, ctx_f64, ctx_i64, pack_arrays
from railflex.errors import InputError, ModelError
from railflex.mjcf import kernel
from railflex.mjcf import native as _native
from railflex.version import __version__

__all__ = ["DATA_FIELDS", "DEFAULT_CPU", "ExportedModel", "export_mjcf"]

#: mjData fields whose byte offsets a relocation of kind 2 writes (index = target; the C shim's
#: ``rf_data_field`` lists them in this order)
DATA_FIELDS = ("time", "qpos", "qvel", "xpos", "xmat", "qfrc_passive", "userdata", "qacc")
_MAGIC = 0x3130305058464C52  # "RFLXP001"
_HEADER_WORDS = 8
_ALIGN = 64
_REL_ARRAY, _REL_FUNCTION, _REL_FIELD = 0, 1, 2
_POINTER_LO, _POINTER_HI = 1 << 32, 1 << 47  # an unmatched int64 in this range looks like an address
_SOURCE = Path(__file__).with_name("plugin") / "railflex_plugin.c"
# symbols the compiled kernels may refer to besides the shim's stand-ins: the C and math library
_LIBC = frozenset("""memset memcpy memmove exp expm1 log log1p log10 log2 exp2 pow sqrt cbrt sin cos tan
sincos asin acos atan atan2 sinh cosh tanh asinh acosh atanh hypot fmod floor ceil round trunc fabs
fmin fmax copysign erf erfc lgamma tgamma ldexp frexp modf nextafter""".split())
_SHIM = frozenset("""PyExc_RuntimeError PyExc_StopIteration PyExc_SystemError PyExc_ZeroDivisionError
PyExc_ValueError PyExc_IndexError NRT_Free NRT_MemInfo_call_dtor NRT_MemInfo_alloc_aligned PyBytes_FromStringAndSize
PyUnicode_FromString PyErr_Clear PyErr_SetNone PyErr_SetString PyErr_WriteUnraisable Py_DecRef Py_IncRef
numba_do_raise numba_gil_ensure numba_gil_release numba_runtime_build_excinfo_struct
numba_unpickle""".split())

# plugin root context: pipar = [core context, offsets of qpos, qvel, qacc, nq, nv, n_floor, car-body
# qpos and dof addresses], then the floor tables and scratch (see export_mjcf)
(_P_CORE, _P_QPOS, _P_QVEL, _P_QACC, _P_NQ, _P_NV, _P_NF, _P_CBQ, _P_CBD, _N_PIPAR) = range(10)
_N_ROOT = 9


@dataclass(frozen=True)
class ExportedModel:
    """Paths of an export (:func:`export_mjcf`) and the facts a host needs to run it."""

    directory: Path
    xml: Path
    library: Path
    data: Path
    manifest: Path
    plugin_name: str
    n_steps: int
    dt: float
    floor_names: tuple[str, ...]


# --- the two entry points the C shim calls ------------------------------------------------------
@numba.njit(cache=True)
def _passive(root):
    pipar = ctx_i64(numba.carray(address_i64(root), (6 * _N_ROOT,)), 0, 1)
    return pipar[_P_CORE]


@numba.njit(cache=True)
def _floor_sensor(root, d, out):
    ctx = numba.carray(address_i64(root), (6 * _N_ROOT,))
    pipar = ctx_i64(ctx, 0, 1)
    nq = pipar[_P_NQ]
    nv = pipar[_P_NV]
    nf = pipar[_P_NF]
    qpos = numba.carray(address_f64(numba.carray(address_i64(d + pipar[_P_QPOS]), (1,))[0]), (nq,))
    qvel = numba.carray(address_f64(numba.carray(address_i64(d + pipar[_P_QVEL]), (1,))[0]), (nv,))
    qacc = numba.carray(address_f64(numba.carray(address_i64(d + pipar[_P_QACC]), (1,))[0]), (nv,))
    acc = numba.carray(address_f64(out), (nf, 3))
    kernel.floor_kinematics(qpos, qvel, qacc, pipar[_P_CBQ], pipar[_P_CBD], ctx_i64(ctx, 1, 1), ctx_i64(ctx, 2, 1),
                            ctx_f64(ctx, 3, 2), ctx_f64(ctx, 4, 3), ctx_f64(ctx, 7, 2), ctx_f64(ctx, 8, 2), acc,
                            ctx_f64(ctx, 5, 2), ctx_f64(ctx, 6, 2))


@functools.lru_cache(maxsize=1)
def _entries():
    """(passive, sensor) cfuncs: ``void passive(int64 root, int64 d)``,
    ``void sensor(int64 root, int64 d, int64 out)``."""

    def passive(root, d):
        _native._callback_core(_passive(root), d)

    def sensor(root, d, out):
        _floor_sensor(root, d, out)

    return (numba.cfunc(types.void(types.int64, types.int64))(passive),
            numba.cfunc(types.void(types.int64, types.int64, types.int64))(sensor))


# --- collecting the run's arrays and functions -------------------------------------------------
def _walk(obj, arrays: dict, funcs: dict, depth: int = 0) -> None:
    from numba.core.ccallback import CFunc  # numba's cfunc type (for its library and address)

    if depth > 16:
        return
    if isinstance(obj, np.ndarray):
        if obj.dtype in (np.float64, np.int64) and obj.flags.c_contiguous:
            arrays.setdefault(obj.ctypes.data, obj)
        return
    if isinstance(obj, CFunc):
        if obj.address is not None:
            funcs[int(obj.address)] = obj
        return
    if isinstance(obj, (tuple, list)):
        for x in obj:
            _walk(x, arrays, funcs, depth + 1)
    elif isinstance(obj, dict):
        for x in obj.values():
            _walk(x, arrays, funcs, depth + 1)
    elif hasattr(obj, "__dataclass_fields__"):
        for k in obj.__dataclass_fields__:
            _walk(getattr(obj, k), arrays, funcs, depth + 1)


class _Blob:
    """The data file under construction: arrays at aligned offsets, relocations."""

    def __init__(self, arrays: dict[int, np.ndarray]):
        self.arrays = arrays
        self.offset: dict[int, int] = {}
        self.order: list[int] = []
        pos = 0
        for addr, a in sorted(arrays.items()):
            self.offset[addr] = pos
            self.order.append(addr)
            pos += -(-max(a.nbytes, 8) // _ALIGN) * _ALIGN
        self.size = pos
        self.ranges = sorted((addr, addr + max(a.nbytes, 1), addr) for addr, a in arrays.items())
        self.relocs: list[tuple[int, int, int]] = []  # (byte offset in data area, kind, target)

    def find(self, value: int) -> int | None:
        """Data-area byte offset of the address ``value`` (inside a known array), else None."""
        for lo, hi, addr in self.ranges:
            if lo <= value < hi:
                return self.offset[addr] + (value - lo)
        return None


def _relocations(blob: _Blob, fixed: dict[tuple[int, int], tuple[int, int]],
                 func_index: dict[int, int]) -> None:
    """Every address-valued int64 of every int64 array: known arrays (kind 0), known functions
    (kind 1); ``fixed`` {(array address, index): (kind, target)} are given (data fields)."""
    for addr in blob.order:
        a = blob.arrays[addr]
        if a.dtype != np.int64:
            continue
        flat = a.reshape(-1)
        given = {i for (a_addr, i) in fixed if a_addr == addr}
        for i in sorted(given):
            kind, target = fixed[(addr, i)]
            blob.relocs.append((blob.offset[addr] + 8 * i, kind, target))
        for idx in np.flatnonzero(flat != 0):
            i = int(idx)
            if i in given:
                continue
            where = blob.offset[addr] + 8 * i
            v = int(flat[i])
            if v in func_index:
                blob.relocs.append((where, _REL_FUNCTION, func_index[v]))
                continue
            off = blob.find(v)
            if off is not None:
                blob.relocs.append((where, _REL_ARRAY, off))
                continue
            if _POINTER_LO <= v < _POINTER_HI:
                raise ModelError(f"export mjcf: an int64 array ({a.shape}) holds {v:#x}, which looks like an "
                                 "address of an array or function the run does not reference (cannot relocate)")


def _data_file(nm, root_arrays, pipar: np.ndarray, root_ctx: np.ndarray) -> tuple[bytes, list]:
    """(bytes, the cfuncs in function-index order) of the data file of ``nm``."""
    arrays: dict[int, np.ndarray] = {}
    funcs: dict[int, object] = {}
    _walk((nm.context, nm.keep, root_arrays, root_ctx), arrays, funcs)
    passive, sensor = _entries()
    order = [passive, sensor] + [funcs[a] for a in sorted(funcs)]
    func_index = {int(f.address): k for k, f in enumerate(order)}
    ipar = nm.context  # the core context; its ipar array is entry 46
    ipar_addr = int(ipar[6 * 46])
    if ipar_addr not in arrays:
        raise ModelError("export mjcf: the native context's parameter array is not reachable")
    fixed = {(ipar_addr, _native._OFF_TIME + k): (_REL_FIELD, k) for k in range(7)}
    fixed[(pipar.ctypes.data, _P_QPOS)] = (_REL_FIELD, DATA_FIELDS.index("qpos"))
    fixed[(pipar.ctypes.data, _P_QVEL)] = (_REL_FIELD, DATA_FIELDS.index("qvel"))
    fixed[(pipar.ctypes.data, _P_QACC)] = (_REL_FIELD, DATA_FIELDS.index("qacc"))
    blob = _Blob(arrays)
    _relocations(blob, fixed, func_index)
    n_rel = len(blob.relocs)
    rel_off = 8 * _HEADER_WORDS
    data_off = -(-(rel_off + 32 * n_rel) // _ALIGN) * _ALIGN
    buf = bytearray(data_off + blob.size)
    for addr in blob.order:
        a = blob.arrays[addr]
        o = data_off + blob.offset[addr]
        buf[o:o + a.nbytes] = a.tobytes()
    rel = np.zeros((n_rel, 4), np.int64)
    for k, (where, kind, target) in enumerate(blob.relocs):
        rel[k] = (data_off + where, kind, data_off + target if kind == _REL_ARRAY else target, 0)
        buf[data_off + where:data_off + where + 8] = b"\0" * 8  # patched when mapped
    buf[rel_off:rel_off + rel.nbytes] = rel.tobytes()
    root_off = data_off + blob.offset[root_ctx.ctypes.data]
    # header: magic, size, relocations (count, offset), root context offset, floor points,
    # userdata index of the run flags (the plugin warns when a flag appears), data hash (set later)
    header = np.array([_MAGIC, len(buf), n_rel, rel_off, root_off, int(pipar[_P_NF]), _native._H_FLAGS, 0], np.int64)
    buf[:8 * _HEADER_WORDS] = header.tobytes()
    return bytes(buf), order


# --- code: LLVM objects and the shim -------------------------------------------------------------
def _object_code(cfunc, target_machine) -> tuple[bytes, str]:
    """Position-independent object code of ``cfunc``'s library with every symbol but the entry
    internal (the libraries of several cfuncs each hold copies of shared helpers), and the
    entry's symbol name. Refuses code that needs runtime symbols the shim does not provide."""
    import llvmlite.binding as llvm

    lib = cfunc._library
    entry = cfunc.native_name
    # the library's module for linking: its IR with everything it links in (also for a cfunc
    # whose machine code came from numba's disk cache, where the final module is empty)
    mod = llvm.parse_assembly(str(lib._get_module_for_linking()))
    undefined, found = [], False
    for f in mod.functions:
        if f.is_declaration:
            if not f.name.startswith("llvm."):
                undefined.append(f.name)
        elif f.name == entry:
            f.linkage = "external"
            found = True
        else:
            f.linkage = "internal"
    if not found:
        raise ModelError(f"export mjcf: the IR of compiled kernel {entry[:60]}... is not available")
    for g in mod.global_variables:
        if g.is_declaration:
            undefined.append(g.name)
        else:
            g.linkage = "internal"
    bad = sorted(set(undefined) - _LIBC - _SHIM)
    if bad:
        raise ModelError(f"export mjcf: compiled kernel {entry[:60]}... needs runtime symbols the plugin does "
                         f"not provide: {bad[:8]}")
    mod.verify()
    return target_machine.emit_object(mod), entry


#: default target CPU of the plugin's machine code: x86-64 with SSE4.2/POPCNT (x86-64-v2,
#: every x86-64 CPU since about 2009), so an export runs on other machines of the fleet;
#: "host" uses every feature of this CPU (AVX-512 here: such a library crashes with SIGILL on
#: a CPU without them, and under valgrind)
DEFAULT_CPU = "x86-64-v2"


def _target_machine(cpu: str = DEFAULT_CPU):
    import llvmlite.binding as llvm

    target = llvm.Target.from_default_triple()
    if cpu == "host":
        name, features = llvm.get_host_cpu_name(), llvm.get_host_cpu_features().flatten()
    else:
        name, features = str(cpu), ""
    # LLVM only prints "'NAME' is not a recognized processor" on stderr and goes on with a
    # generic CPU: read its stderr to turn that into an error
    read_end, write_end = os.pipe()
    saved = os.dup(2)
    try:
        os.dup2(write_end, 2)
        tm = target.create_target_machine(cpu=name, features=features, opt=3, reloc="pic", codemodel="default")
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(write_end)
    with os.fdopen(read_end, "rb") as said:
        text = said.read().decode(errors="replace")
    if "not a recognized processor" in text:
        raise InputError(f"cpu: expected 'host' or an LLVM CPU name such as x86-64-v2/x86-64-v3, got {cpu!r}")
    return tm


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise ModelError("export --format mjcf: a C compiler is needed to build the plugin library "
                         "(install cc/gcc/clang or set CC)")
    return cc


def _mujoco_paths() -> tuple[Path, Path]:
    base = Path(mujoco.__file__).parent
    inc = base / "include"
    libs = sorted(base.glob("libmujoco.so*"))
    if not (inc / "mujoco" / "mujoco.h").is_file() or not libs:
        raise ModelError("export --format mjcf: the installed mujoco package has no C headers or libmujoco "
                         "(expected the PyPI wheel's include/ and libmujoco.so)")
    return inc, libs[0]


def _build_library(out_dir: Path, objects: list[tuple[bytes, str]], plugin_name: str, data_hash: int) -> Path:
    cc = _compiler()
    inc, libmj = _mujoco_paths()
    src_dir = out_dir / "plugin"
    src_dir.mkdir(exist_ok=True)
    shutil.copyfile(_SOURCE, src_dir / _SOURCE.name)
    lines = ["/* generated by railflex.mjcf.plugin_export: this export's plugin name and functions */",
             f'#define RAILFLEX_PLUGIN_NAME "{plugin_name}"',
             f"#define RAILFLEX_DATA_HASH {data_hash}LL",
             f"#define RAILFLEX_N_FUNCS {len(objects)}"]
    for k, (_, sym) in enumerate(objects):
        lines.append(f'extern void rf_fn_{k}(void) __asm__("{sym}");')
    lines.append("static void* const rf_functions[RAILFLEX_N_FUNCS] = {"
                 + ", ".join(f"(void*)rf_fn_{k}" for k in range(len(objects))) + "};")
    (src_dir / "railflex_plugin_gen.h").write_text("\n".join(lines) + "\n")
    lib = out_dir / "librailflex_vehicle.so"
    with tempfile.TemporaryDirectory() as tmp:
        objs = []
        for k, (code, _) in enumerate(objects):
            p = Path(tmp) / f"kernel_{k}.o"
            p.write_bytes(code)
            objs.append(str(p))
        cmd = [cc, "-shared", "-fPIC", "-O2", "-std=gnu11", "-fvisibility=hidden", f"-I{inc}", f"-I{src_dir}",
               "-o", str(lib), str(src_dir / _SOURCE.name), *objs, f"-L{libmj.parent}", f"-l:{libmj.name}", "-lm"]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise ModelError(f"export --format mjcf: building the plugin library failed:\n{res.stderr.strip()[-2000:]}")
    return lib


# --- the model file --------------------------------------------------------------------------
_OPTIONS = ("timestep", "gravity", "integrator", "disableflags", "enableflags", "iterations", "tolerance")
_INERTIAL = {"pos": "ipos", "quat": "iquat", "diaginertia": "inertia"}
_NOT_NUMERIC = frozenset({"name", "type", "class", "childclass", "mocap", "site", "joint", "tendon", "body",
                          "body1", "body2", "geom", "geom1", "geom2", "objtype", "objname", "limited",
                          "ctrllimited", "forcelimited", "actlimited", "angle", "model", "plugin", "instance",
                          "contype", "conaffinity", "group", "condim", "priority"})


def _exact(el: ET.Element, obj, aliases: dict | None = None) -> None:
    """Rewrite ``el``'s numeric attributes with the full precision of the spec object ``obj``
    (MuJoCo's XML writer prints 6 significant digits)."""
    aliases = aliases or {}
    for attr, text in list(el.attrib.items()):
        if attr in _NOT_NUMERIC:
            continue
        key = aliases.get(attr, attr)
        src = obj if hasattr(obj, key) else getattr(obj, "alt", None)
        if src is None or not hasattr(src, key):
            continue
        val = getattr(src, key)
        if isinstance(val, (bool, str, np.bool_)) or val is None:
            continue
        try:
            arr = np.atleast_1d(np.asarray(val, float)).ravel()
        except (TypeError, ValueError):
            continue
        n = len(text.split())
        if n == 0 or n > arr.size:
            continue
        el.set(attr, " ".join(repr(float(x)) for x in arr[:n]))


def _exact_body(el: ET.Element, body) -> None:
    _exact(el, body)
    lists = {"joint": list(body.joints), "geom": list(body.geoms), "site": list(body.sites),
             "body": list(body.bodies), "camera": list(body.cameras), "light": list(body.lights)}
    seen = {k: 0 for k in lists}
    for child in el:
        tag = "joint" if child.tag == "freejoint" else child.tag
        if tag == "inertial":
            full = np.asarray(body.fullinertia, float)
            if np.all(np.isfinite(full)) and np.any(full != 0.0):  # written as principal axes: give it back
                for a in ("quat", "diaginertia"):
                    child.attrib.pop(a, None)
                child.set("fullinertia", " ".join(repr(float(x)) for x in full))
            _exact(child, body, _INERTIAL)
        elif tag in lists and seen[tag] < len(lists[tag]):
            obj = lists[tag][seen[tag]]
            seen[tag] += 1
            if tag == "body":
                _exact_body(child, obj)
            else:
                _exact(child, obj)


def _exact_xml(spec, root: ET.Element) -> None:
    """Full-precision numbers for the elements railflex vehicles use (bodies and their
    children, tendons, actuators, sensors, equalities, keys, numerics, options); the
    caller checks the compiled result field by field."""
    wb = root.find("worldbody")
    if wb is not None:
        _exact_body(wb, spec.worldbody)
    opt = root.find("option")
    if opt is not None:
        _exact(opt, spec.option)
    for section, objs in (("tendon", spec.tendons), ("actuator", spec.actuators), ("sensor", spec.sensors),
                          ("equality", spec.equalities), ("keyframe", spec.keys), ("custom", spec.numerics),
                          ("contact", spec.pairs)):
        sec = root.find(section)
        if sec is None:
            continue
        children = [c for c in sec if section != "contact" or c.tag == "pair"]
        for c, obj in zip(children, list(objs)):
            _exact(c, obj)


def _model_xml(nm, plugin_name: str, data_name: str, out_dir: Path, n_floor: int) -> str:
    v = nm.vehicle
    spec = v.spec.copy()
    spec.nuserdata = int(nm.layout.size)
    for name in _OPTIONS:  # railflex sets some on the compiled model (native._recompiled copies them)
        setattr(spec.option, name, getattr(nm.model.opt, name))
    key = spec.add_key()
    key.name = "start"
    key.qpos = np.asarray(v.qpos0, float).tolist()
    key.qvel = np.asarray(v.qvel0, float).tolist()
    key.time = 0.0
    root = ET.fromstring(spec.to_xml())
    _exact_xml(spec, root)
    text = ET.tostring(root, encoding="unicode")
    try:
        plain = mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        raise ModelError(f"export mjcf: the written MJCF does not compile: {exc}") from None
    skip = {"numeric_adr", "numeric_size", "numeric_data", "name_numericadr", "names", "names_map", "paths",
            "name_keyadr", "nkey"}
    for name in dir(nm.model):
        a = getattr(nm.model, name, None)
        if (name.startswith("_") or name in skip or name.startswith("key_") or not isinstance(a, np.ndarray)
                or a.dtype == object):
            continue
        b = getattr(plain, name, None)
        if not isinstance(b, np.ndarray) or a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
            raise ModelError(f"export mjcf: model field {name} differs after writing the MJCF (not carried "
                             "exactly by the XML)")
    for name in _OPTIONS:
        if not np.array_equal(np.asarray(getattr(plain.opt, name)), np.asarray(getattr(nm.model.opt, name))):
            raise ModelError(f"export mjcf: option {name} differs after writing the MJCF")
    ext = ET.SubElement(root, "extension")
    pl = ET.SubElement(ext, "plugin", {"plugin": plugin_name})
    inst = ET.SubElement(pl, "instance", {"name": "railflex"})
    for k, val in (("data", data_name), ("dir", str(out_dir.resolve())), ("nfloor", str(n_floor)),
                   ("timestep", repr(float(nm.model.opt.timestep)))):
        ET.SubElement(inst, "config", {"key": k, "value": val})
    sens = root.find("sensor")
    if sens is None:
        sens = ET.SubElement(root, "sensor")
    ET.SubElement(sens, "plugin", {"name": "railflex_floor_acc", "instance": "railflex"})
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def export_mjcf(nm, out_dir, *, name: str = "vehicle", cpu: str = DEFAULT_CPU) -> ExportedModel:
    """Write ``nm`` (a :class:`~railflex.mjcf.native.NativeModel`) as an MJCF folder with its
    engine plugin (module docstring); returns the :class:`ExportedModel`. The force elements'
    and controller's states are taken at their initial values (``nm.reset_data``). ``cpu``:
    target CPU of the library's machine code (:data:`DEFAULT_CPU`, "host", or an LLVM CPU name)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: expected a folder, {out.name} is a file")
    if not str(name).replace("-", "_").isidentifier():
        raise InputError(f"name: expected a plain file name, got {name!r}")
    tm = _target_machine(cpu)  # checks cpu before anything is written
    out.mkdir(parents=True, exist_ok=True)
    v = nm.vehicle
    nm.new_data()  # resets the force elements and the controller to their initial states
    nf = len(v.floor_points)
    pipar = np.zeros(_N_PIPAR, np.int64)
    pipar[[_P_NQ, _P_NV, _P_NF, _P_CBQ, _P_CBD]] = nm.model.nq, nm.model.nv, nf, v.cb_qadr, v.cb_dadr
    pipar[_P_CORE] = nm.context.ctypes.data
    root_arrays = [pipar, np.ascontiguousarray(v.mode_qadr, np.int64), np.ascontiguousarray(v.mode_dadr, np.int64),
                   np.ascontiguousarray(v.fp_r, float), np.ascontiguousarray(v.fp_phi, float), np.zeros((3, 3)),
                   np.zeros((8, 3)), np.zeros((max(nf, 1), 3)), np.zeros((max(nf, 1), 3))]
    root_ctx = pack_arrays(*root_arrays)
    data, order = _data_file(nm, root_arrays, pipar, root_ctx)
    objects = [_object_code(f, tm) for f in order]
    h = hashlib.sha256(data)
    for code, sym in objects:
        h.update(code)
        h.update(sym.encode())
    digest = h.digest()
    data_hash = int.from_bytes(digest[:7], "little")  # positive, fits int64
    data = data[:8 * 7] + np.int64(data_hash).tobytes() + data[8 * 8:]
    plugin_name = f"railflex.vehicle.{digest.hex()[:12]}"
    data_path = out / f"{name}.rfdata"
    data_path.write_bytes(data)
    lib = _build_library(out, objects, plugin_name, data_hash)
    xml_path = out / f"{name}.xml"
    xml_path.write_text(_model_xml(nm, plugin_name, data_path.name, out, nf))
    manifest = {
        "format": "railflex-mjcf-export/1",
        "model": xml_path.name, "plugin_library": lib.name, "plugin": plugin_name, "data": data_path.name,
        "cpu": cpu, "timestep_s": nm.dt, "steps_tabulated": nm.n_steps, "duration_s": (nm.n_steps - 1) * nm.dt,
        "timestep_note": "step the model at timestep_s only: the tabulated inputs, the series elements' "
                         "exact update, the step-matched modal mass and damping (joint armature "
                         "and damping) and the implicit joint damping folded into the armature "
                         "(armature + timestep * damping, with eulerdamp disabled) belong to it",
        "keyframe": "start",
        "data_lookup": "beside the plugin library, then config 'dir' (the export folder), "
                       "$RAILFLEX_PLUGIN_DATA_DIR, the working folder",
        "flags": {"where": f"userdata[{_native._H_FLAGS}]",
                  "bits": {str(_native.FLAG_BEYOND_TABLE): "past the tabulated track input (last row held)",
                           str(_native.FLAG_CONTROLLER_EXHAUSTED): "more controller calls than prepared "
                                                                    "(voltages held)"}},
        "sensor": {"name": "railflex_floor_acc", "unit": "m/s^2",
                   "layout": "floor point x (x, y, z), world axes, rigid + elastic, without gravity",
                   "floor_points": [p.name for p in v.floor_points]},
        "run": ["import mujoco", f"mujoco.mj_loadPluginLibrary('{lib.name}')",
                f"m = mujoco.MjModel.from_xml_path('{xml_path.name}')", "d = mujoco.MjData(m)",
                "mujoco.mj_resetDataKeyframe(m, d, 0)", "mujoco.mj_step(m, d)"],
    }
    manifest["railflex_version"] = __version__
    man = out / "manifest.json"
    man.write_text(json.dumps(manifest, indent=2) + "\n")
    return ExportedModel(directory=out, xml=xml_path, library=lib, data=data_path, manifest=man,
                         plugin_name=plugin_name, n_steps=nm.n_steps, dt=nm.dt, floor_names=tuple(p.name for p in v.floor_points))
