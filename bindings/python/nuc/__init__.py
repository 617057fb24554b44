"""nuc for Python: non-revisiting uniform coverage paths on curved surfaces.

A thin ctypes layer over the C ABI of the shared library (``nuc_c.h``): no compiled
extension, so it works with any CPython 3.  Arrays are accepted as lists (of tuples) or as
NumPy arrays; results come back as NumPy arrays when NumPy is importable, else as lists of
tuples.  Every library error raises :class:`NucError` (or a subclass) carrying the
library's message.

Finding the library: ``NUC_LIBRARY`` (a path to libnuc.so), else a libnuc.so next to this
package, else the system's (``ctypes.util.find_library("nuc")``).  ``NUC_PYTHON_NO_NUMPY=1``
makes the module behave as if NumPy were absent.

    import nuc
    mesh = nuc.Mesh.load("part.stl")
    path = mesh.skeleton()
    print(len(path), path.length())
    path.save_csv("path.csv")

Thread safety: as the C ABI: distinct objects may be used from distinct threads; one object
must not be used from two threads at once.  ctypes releases the GIL during each call.
"""
import ctypes
import ctypes.util
import glob
import os

__all__ = ["NucError", "InvalidArgument", "InvalidMesh", "NucIOError", "ParseError", "Unsupported",
           "Cancelled", "BudgetExceeded", "Mesh", "Path", "Topology", "version", "version_number",
           "library_path"]

# ---- NumPy (optional) ---------------------------------------------------------------
np = None
if os.environ.get("NUC_PYTHON_NO_NUMPY", "") not in ("1", "true", "yes"):
    try:
        import numpy as np  # noqa: F811
    except ImportError:  # pragma: no cover - depends on the interpreter
        np = None

HAVE_NUMPY = np is not None

# ---- the library --------------------------------------------------------------------


def _find_library():
    env = os.environ.get("NUC_LIBRARY")
    if env:
        return env
    here = os.path.dirname(os.path.abspath(__file__))
    for pattern in ("libnuc.so", "libnuc.so.*", "libnuc.dylib", "nuc.dll"):
        found = sorted(glob.glob(os.path.join(here, pattern)))
        if found:
            return found[0]
    name = ctypes.util.find_library("nuc")
    if name:
        return name
    return "libnuc.so.0"


library_path = _find_library()
try:
    _lib = ctypes.CDLL(library_path)
except OSError as exc:  # pragma: no cover
    raise ImportError("nuc: cannot load the shared library %r (set NUC_LIBRARY to libnuc.so): %s"
                      % (library_path, exc))

_c_int = ctypes.c_int
_i32 = ctypes.c_int32
_u32 = ctypes.c_uint32
_size = ctypes.c_size_t
_dbl = ctypes.c_double
_vp = ctypes.c_void_p
_str = ctypes.c_char_p
_P = ctypes.POINTER


def _fn(name, restype, *argtypes):
    f = getattr(_lib, name)
    f.restype = restype
    f.argtypes = list(argtypes)
    return f


# Status codes (nuc_status): fixed values.
OK = 0
_ERRORS = {}


class NucError(Exception):
    """A call into nuc failed. ``status`` is the nuc_status code, ``code`` its name."""

    def __init__(self, status, message):
        self.status = status
        self.code = _lib.nuc_status_string(status).decode()
        self.message = message
        Exception.__init__(self, "%s: %s" % (self.code, message) if message else self.code)


class InvalidArgument(NucError, ValueError):
    pass


class InvalidMesh(NucError, ValueError):
    pass


class NucIOError(NucError, OSError):
    pass


class ParseError(NucError, ValueError):
    pass


class Unsupported(NucError):
    pass


class Cancelled(NucError):
    pass


class BufferTooSmall(NucError):
    pass


class OutOfMemory(NucError, MemoryError):
    pass


class InternalError(NucError):
    pass


class BudgetExceeded(NucError):
    pass


class NullPointer(NucError, ValueError):
    pass


_ERRORS.update({1: InvalidArgument, 2: InvalidMesh, 3: NucIOError, 4: ParseError, 5: Unsupported,
                6: Cancelled, 7: BufferTooSmall, 8: OutOfMemory, 9: InternalError, 10: BudgetExceeded,
                11: NullPointer})

_lib.nuc_status_string.restype = _str
_lib.nuc_status_string.argtypes = [_c_int]
_fn("nuc_version", _str)
_fn("nuc_version_number", _u32)


def version():
    """Version string of the loaded library, e.g. "0.1.0"."""
    return _lib.nuc_version().decode()


def version_number():
    """MAJOR*10000 + MINOR*100 + PATCH of the loaded library."""
    return _lib.nuc_version_number()


def _raise(status, message):
    raise _ERRORS.get(status, NucError)(status, message)


def _check(status, handle_error):
    """Raises for a non-zero status; handle_error() gives the handle's message."""
    if status != OK:
        msg = handle_error()
        _raise(status, msg.decode("utf-8", "replace") if isinstance(msg, bytes) else msg)


def _path_arg(p):
    return os.fsencode(p)


# ---- arrays ---------------------------------------------------------------------------


def _flat_doubles(data, width, what):
    """(ctypes array or pointer, rows) from an (n, width) array-like or a flat sequence."""
    if HAVE_NUMPY and isinstance(data, np.ndarray):
        a = np.ascontiguousarray(data, dtype=np.float64)
        if a.ndim == 2 and a.shape[1] != width:
            raise ValueError("%s: expected %d columns, got %d" % (what, width, a.shape[1]))
        a = a.reshape(-1)
        if a.size % width:
            raise ValueError("%s: %d values is not a multiple of %d" % (what, a.size, width))
        return a, a.ctypes.data_as(_P(_dbl)), a.size // width
    flat = []
    for row in data:
        if isinstance(row, (int, float)):
            flat.append(float(row))
        else:
            row = list(row)
            if len(row) != width:
                raise ValueError("%s: expected rows of %d values, got %d" % (what, width, len(row)))
            flat.extend(float(x) for x in row)
    if len(flat) % width:
        raise ValueError("%s: %d values is not a multiple of %d" % (what, len(flat), width))
    arr = (_dbl * max(1, len(flat)))(*flat)
    return arr, ctypes.cast(arr, _P(_dbl)), len(flat) // width


def _faces_arrays(faces):
    """(keepalive, indices ptr, num_faces, sizes ptr or None, fixed size)."""
    if HAVE_NUMPY and isinstance(faces, np.ndarray):
        a = np.ascontiguousarray(faces, dtype=np.int32)
        if a.ndim != 2:
            raise ValueError("faces: a NumPy array must be (num_faces, corners)")
        return a, a.ctypes.data_as(_P(_i32)), a.shape[0], None, a.shape[1]
    faces = [list(f) for f in faces]
    sizes = [len(f) for f in faces]
    flat = [int(i) for f in faces for i in f]
    idx = (_i32 * max(1, len(flat)))(*flat)
    if sizes and all(s == sizes[0] for s in sizes):
        return idx, ctypes.cast(idx, _P(_i32)), len(faces), None, sizes[0]
    sz = (_i32 * max(1, len(sizes)))(*sizes)
    return (idx, sz), ctypes.cast(idx, _P(_i32)), len(faces), ctypes.cast(sz, _P(_i32)), 0


def _rows(buf, n, width, dtype="float64"):
    """n rows of width values from a ctypes buffer: ndarray (n, width) or list of tuples."""
    if HAVE_NUMPY:
        a = np.ctypeslib.as_array(buf, shape=(n * width,)) if n else np.zeros(0, dtype=dtype)
        return np.array(a, dtype=dtype).reshape(n, width)
    return [tuple(buf[i * width:(i + 1) * width]) for i in range(n)]


def _query(fn, ctype, width, *lead):
    """Size query then copy, following the C ABI's buffer convention."""
    count = _size(0)
    st = fn(*lead, None, 0, ctypes.byref(count))
    if st not in (OK, 7):
        _raise(st, "size query failed")
    n = count.value
    buf = (ctype * max(1, n))()
    st = fn(*lead, buf, n, ctypes.byref(count))
    if st != OK:
        _raise(st, "copy failed")
    return buf, n // width if width else n


# ---- declarations ---------------------------------------------------------------------
class _Topology(ctypes.Structure):
    _fields_ = [("struct_size", _u32), ("vertices", _i32), ("faces", _i32), ("edges", _i32),
                ("components", _i32), ("boundary_loops", _i32), ("isolated_vertices", _i32),
                ("euler_characteristic", _i32), ("genus", _i32)]


class _RepairParams(ctypes.Structure):
    _fields_ = [("struct_size", _u32), ("weld_tolerance", _dbl), ("weld", _i32), ("drop_degenerate", _i32),
                ("drop_duplicates", _i32), ("orient", _i32), ("drop_unreferenced", _i32),
                ("drop_non_finite", _i32)]


class _SkeletonParams(ctypes.Structure):
    _fields_ = [("struct_size", _u32), ("strategy", _i32), ("start_facet", _i32)]


class _MeshProblem(ctypes.Structure):
    _fields_ = [("kind", _i32), ("element", _i32)]


_MESH = _vp
_PATH = _vp
_fn("nuc_mesh_create", _c_int, _P(_MESH))
_fn("nuc_mesh_destroy", None, _MESH)
_fn("nuc_mesh_last_error", _str, _MESH)
_fn("nuc_mesh_set", _c_int, _MESH, _P(_dbl), _size, _P(_i32), _size, _P(_i32), _i32)
_fn("nuc_mesh_set_repaired", _c_int, _MESH, _P(_dbl), _size, _P(_i32), _size, _P(_i32), _i32,
    _P(_RepairParams), _P(_str))
_fn("nuc_mesh_validate_arrays", _c_int, _MESH, _P(_dbl), _size, _P(_i32), _size, _P(_i32), _i32,
    _P(_MeshProblem), _size, _P(_size))
_fn("nuc_problem_kind_string", _str, _i32)
_fn("nuc_mesh_load", _c_int, _MESH, _str)
_fn("nuc_mesh_save", _c_int, _MESH, _str)
_fn("nuc_mesh_vertex_count", _size, _MESH)
_fn("nuc_mesh_face_count", _size, _MESH)
_fn("nuc_mesh_get_positions", _c_int, _MESH, _P(_dbl), _size, _P(_size))
_fn("nuc_mesh_get_faces", _c_int, _MESH, _P(_i32), _size, _P(_size), _P(_i32), _size, _P(_size))
_fn("nuc_mesh_topology", _c_int, _MESH, _P(_Topology))
_fn("nuc_repair_params_default", None, _P(_RepairParams))
_fn("nuc_subdivide", _c_int, _MESH, _MESH)
_fn("nuc_mesh_copy", _c_int, _MESH, _MESH)
_fn("nuc_mesh_area_bounds", _c_int, _MESH, _P(_dbl), _P(_dbl))
_fn("nuc_path_create", _c_int, _P(_PATH))
_fn("nuc_path_destroy", None, _PATH)
_fn("nuc_path_last_error", _str, _PATH)
_fn("nuc_path_waypoint_count", _size, _PATH)
_fn("nuc_path_segment_count", _size, _PATH)
_fn("nuc_path_get_waypoints", _c_int, _PATH, _P(_dbl), _size, _P(_size))
_fn("nuc_path_get_subfacets", _c_int, _PATH, _P(_i32), _size, _P(_size))
_fn("nuc_path_get_segments", _c_int, _PATH, _P(_size), _size, _P(_size))
_fn("nuc_path_set", _c_int, _PATH, _P(_dbl), _size)
_fn("nuc_path_set_segments", _c_int, _PATH, _P(_dbl), _size, _P(_size), _size)
_fn("nuc_path_length", _dbl, _PATH)
_fn("nuc_path_save_csv", _c_int, _PATH, _str)
_fn("nuc_path_load_csv", _c_int, _PATH, _str)
_fn("nuc_skeleton_params_default", None, _P(_SkeletonParams))
_fn("nuc_skeleton", _c_int, _MESH, _P(_SkeletonParams), _PATH)


class _Handle(object):
    """Owns one C handle; released by close() or when garbage-collected."""
    _create = _destroy = _last_error = None

    def __init__(self):
        h = _vp()
        st = type(self)._create(ctypes.byref(h))
        if st != OK:
            _raise(st, "cannot create a handle")
        self._h = h

    def close(self):
        h, self._h = getattr(self, "_h", None), None
        if h:
            type(self)._destroy(h)

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _error(self):
        return type(self)._last_error(self._h)

    def _call(self, fn, *args):
        _check(fn(self._h, *args), self._error)


class Topology(object):
    """vertices, faces, edges, components, boundary_loops, isolated_vertices,
    euler_characteristic, genus."""
    __slots__ = ("vertices", "faces", "edges", "components", "boundary_loops", "isolated_vertices",
                 "euler_characteristic", "genus")

    def __init__(self, t):
        for k in self.__slots__:
            setattr(self, k, getattr(t, k))

    def __repr__(self):
        return "Topology(%s)" % ", ".join("%s=%d" % (k, getattr(self, k)) for k in self.__slots__)


_STRATEGIES = {"paper": 0, "breadth-first": 1, "bfs": 1}
_PROBLEM_KINDS = ("empty mesh", "bad index", "non-finite coordinate", "degenerate face", "duplicate face",
                  "non-manifold edge", "non-manifold vertex", "inconsistent orientation", "too large")


class Mesh(_Handle):
    """An indexed polygon mesh (triangles, quads, n-gons), always valid once set.

    ``Mesh(vertices, faces)`` copies and validates the arrays (raises InvalidMesh naming the
    face or vertex); ``Mesh.load(file)`` reads OBJ/OFF/STL/PLY.  faces: an (F, k) integer
    array or a list of index lists of any lengths."""
    _create = _lib.nuc_mesh_create
    _destroy = _lib.nuc_mesh_destroy
    _last_error = _lib.nuc_mesh_last_error

    def __init__(self, vertices=None, faces=None, repair=False, **repair_options):
        _Handle.__init__(self)
        self.repair_report = None
        if vertices is not None or faces is not None:
            self.set(vertices if vertices is not None else [], faces if faces is not None else [],
                     repair=repair, **repair_options)

    @classmethod
    def load(cls, file):
        m = cls()
        m._call(_lib.nuc_mesh_load, _path_arg(file))
        return m

    def save(self, file):
        """Format from the extension: .obj .off .stl .ply."""
        self._call(_lib.nuc_mesh_save, _path_arg(file))

    def set(self, vertices, faces, repair=False, **repair_options):
        """Replaces the content. With repair=True the arrays go through the opt-in repair
        (weld, drop degenerate/duplicate faces, orient); options: weld_tolerance, weld,
        drop_degenerate, drop_duplicates, orient, drop_unreferenced, drop_non_finite."""
        keep_v, vp, nv = _flat_doubles(vertices, 3, "vertices")
        keep_f, ip, nf, sp, fixed = _faces_arrays(faces)
        if not repair:
            if repair_options:
                raise TypeError("repair options need repair=True")
            self._call(_lib.nuc_mesh_set, vp, nv, ip, nf, sp, fixed)
            return self
        p = _RepairParams()
        _lib.nuc_repair_params_default(ctypes.byref(p))
        for k, v in repair_options.items():
            if k not in dict(_RepairParams._fields_) or k == "struct_size":
                raise TypeError("unknown repair option %r" % k)
            setattr(p, k, float(v) if k == "weld_tolerance" else int(bool(v)))
        report = _str()
        self._call(_lib.nuc_mesh_set_repaired, vp, nv, ip, nf, sp, fixed, ctypes.byref(p), ctypes.byref(report))
        self.repair_report = report.value.decode() if report.value else ""
        del keep_v, keep_f
        return self

    @staticmethod
    def validate(vertices, faces):
        """Checks arrays without keeping them: a list of (kind, element, ) tuples and the
        messages (empty lists when valid)."""
        keep_v, vp, nv = _flat_doubles(vertices, 3, "vertices")
        keep_f, ip, nf, sp, fixed = _faces_arrays(faces)
        scratch = Mesh()
        cap = 100
        probs = (_MeshProblem * cap)()
        count = _size(0)
        st = _lib.nuc_mesh_validate_arrays(scratch._h, vp, nv, ip, nf, sp, fixed, probs, cap, ctypes.byref(count))
        if st == OK:
            return []
        if st != 2:
            _check(st, scratch._error)
        msgs = scratch._error().decode().split("\n")
        out = []
        for i in range(min(cap, count.value)):
            kind = probs[i].kind
            out.append((_PROBLEM_KINDS[kind] if 0 <= kind < len(_PROBLEM_KINDS) else "unknown",
                        probs[i].element, msgs[i] if i < len(msgs) else ""))
        del keep_v, keep_f
        return out

    def __len__(self):
        return self.face_count

    @property
    def vertex_count(self):
        return _lib.nuc_mesh_vertex_count(self._h)

    @property
    def face_count(self):
        return _lib.nuc_mesh_face_count(self._h)

    @property
    def vertices(self):
        """(V, 3) float64 array, or a list of (x, y, z) tuples without NumPy."""
        buf, n = _query(_lib.nuc_mesh_get_positions, _dbl, 3, self._h)
        return _rows(buf, n, 3)

    @property
    def faces(self):
        """(F, k) int32 array when all faces have k corners (NumPy), else a list of lists."""
        ic, sc = _size(0), _size(0)
        st = _lib.nuc_mesh_get_faces(self._h, None, 0, ctypes.byref(ic), None, 0, ctypes.byref(sc))
        if st not in (OK, 7):
            _raise(st, "size query failed")
        idx = (_i32 * max(1, ic.value))()
        sizes = (_i32 * max(1, sc.value))()
        _check(_lib.nuc_mesh_get_faces(self._h, idx, ic.value, ctypes.byref(ic), sizes, sc.value,
                                       ctypes.byref(sc)), self._error)
        sz = list(sizes[:sc.value])
        if HAVE_NUMPY and sz and all(s == sz[0] for s in sz):
            return np.array(idx[:ic.value], dtype=np.int32).reshape(len(sz), sz[0])
        out, k = [], 0
        for s in sz:
            out.append(list(idx[k:k + s]))
            k += s
        return out

    def topology(self):
        t = _Topology()
        t.struct_size = ctypes.sizeof(t)
        self._call(_lib.nuc_mesh_topology, ctypes.byref(t))
        return Topology(t)

    def area_bounds(self):
        """(area, ((min x, y, z), (max x, y, z)))."""
        a = _dbl()
        b = (_dbl * 6)()
        self._call(_lib.nuc_mesh_area_bounds, ctypes.byref(a), b)
        return a.value, (tuple(b[0:3]), tuple(b[3:6]))

    def copy(self):
        m = Mesh()
        _check(_lib.nuc_mesh_copy(self._h, m._h), m._error)
        return m

    def subdivide(self):
        """Edge subdivision: n quads per n-gon (paper Eq. 1), as a new Mesh."""
        out = Mesh()
        self._call(_lib.nuc_subdivide, out._h)
        return out

    def skeleton(self, strategy="paper", start_facet=None, surface=None):
        """The coverage skeleton: a Path through every sub-facet exactly once (one segment
        per connected component).  strategy: "paper" or "breadth-first"."""
        p = _SkeletonParams()
        _lib.nuc_skeleton_params_default(ctypes.byref(p))
        if strategy not in _STRATEGIES:
            raise InvalidArgument(1, "unknown strategy %r (paper, breadth-first)" % (strategy,))
        p.strategy = _STRATEGIES[strategy]
        p.start_facet = -1 if start_facet is None else int(start_facet)
        if surface is not None:
            _skeleton_surface(p, surface)
        path = Path()
        self._call(_lib.nuc_skeleton, ctypes.byref(p), path._h)
        return path


def _skeleton_surface(p, surface):  # replaced below when the library has surfaces
    raise Unsupported(5, "this library has no surfaces")


class Path(_Handle):
    """Waypoints (position, unit normal) in one or more segments."""
    _create = _lib.nuc_path_create
    _destroy = _lib.nuc_path_destroy
    _last_error = _lib.nuc_path_last_error

    def __init__(self, waypoints=None, segments=None):
        """waypoints: (N, 6) rows x, y, z, nx, ny, nz (a zero normal = "use the surface's")
        or (N, 3) positions; segments: offsets [0, ..., N] (default: one segment)."""
        _Handle.__init__(self)
        if waypoints is not None:
            self.set(waypoints, segments)

    def set(self, waypoints, segments=None):
        if HAVE_NUMPY and isinstance(waypoints, np.ndarray) and waypoints.ndim == 2 and waypoints.shape[1] == 3:
            waypoints = np.hstack([waypoints, np.zeros_like(waypoints, dtype=np.float64)])
        elif not (HAVE_NUMPY and isinstance(waypoints, np.ndarray)):
            waypoints = [tuple(w) + ((0.0, 0.0, 0.0) if len(w) == 3 else ()) for w in waypoints]
        keep, wp, n = _flat_doubles(waypoints, 6, "waypoints")
        if segments is None:
            self._call(_lib.nuc_path_set, wp, n)
        else:
            offs = (_size * max(1, len(segments)))(*[int(s) for s in segments])
            self._call(_lib.nuc_path_set_segments, wp, n, offs, len(segments))
        del keep
        return self

    @classmethod
    def load_csv(cls, file):
        p = cls()
        p._call(_lib.nuc_path_load_csv, _path_arg(file))
        return p

    def save_csv(self, file):
        self._call(_lib.nuc_path_save_csv, _path_arg(file))

    def __len__(self):
        return _lib.nuc_path_waypoint_count(self._h)

    @property
    def segment_count(self):
        return _lib.nuc_path_segment_count(self._h)

    def length(self):
        """Polyline length summed over segments (mesh units)."""
        return _lib.nuc_path_length(self._h)

    @property
    def waypoints(self):
        """(N, 6): x, y, z, nx, ny, nz per waypoint."""
        buf, n = _query(_lib.nuc_path_get_waypoints, _dbl, 6, self._h)
        return _rows(buf, n, 6)

    @property
    def positions(self):
        w = self.waypoints
        return w[:, :3] if HAVE_NUMPY else [r[:3] for r in w]

    @property
    def normals(self):
        w = self.waypoints
        return w[:, 3:] if HAVE_NUMPY else [r[3:] for r in w]

    @property
    def subfacets(self):
        """(N, 2) int32: (facet, corner) of each waypoint's sub-facet, -1 if not from a skeleton."""
        buf, n = _query(_lib.nuc_path_get_subfacets, _i32, 2, self._h)
        return _rows(buf, n, 2, "int32")

    @property
    def segments(self):
        """Offsets [0, ..., N]: segment s is waypoints [off[s], off[s+1])."""
        buf, n = _query(_lib.nuc_path_get_segments, _size, 1, self._h)
        return [int(buf[i]) for i in range(n)]
