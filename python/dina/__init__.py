"""dina: Deformable INteraction Analogy (DINA) from Python.

Given a demo interaction between an anchor (a hand, or a rigid object) and a source object,
``dina.run`` places the same anchor on a new target object so that the interaction is analogous:
RINA (the anchor's rigid pose), then DINA (the hand's articulation too), as in the paper
(sections 3.1-3.2). This package wraps dina's library pipeline, the same code ``dina run`` runs:
with the same inputs and seed the results are the same, bit for bit.

    import dina
    demo = dina.Demo.load("tests/demos/builtin_hand_on_can.toml")
    result = dina.run(demo, *dina.builtin_mesh("slim_can"))
    print(result.scores["dina"]["f1"], result.anchor_transform)
    result.vertices, result.faces        # the final hand, world coordinates (numpy)

Arrays are numpy arrays: vertices (n, 3) float64 in metres, faces (m, 3) integer, transforms 4x4.
Anything with ``.vertices`` and ``.faces`` (a trimesh.Trimesh) is taken as a mesh. Errors are
``dina.DinaError`` with the CLI's messages. Each call releases the GIL while it computes, so
Python threads run analogies in parallel (``threads=1`` per call keeps them from sharing cores).
"""

from __future__ import annotations

import json
import math
import os
import warnings as _warnings
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _dina
from ._dina import DinaError

__version__: str = _dina.__version__
__all__ = ["Demo", "Hand", "Interface", "Result", "DinaError", "itf", "run", "eval", "builtin_mesh", "builtin_names"]

ArrayLike = Any
MeshLike = Union[str, os.PathLike, Tuple[ArrayLike, ArrayLike], Any]


def _mesh_arrays(what: str, vertices: ArrayLike, faces: ArrayLike) -> Tuple[bytes, bytes]:
    """(n, 3) float64 vertices and (m, 3) uint32 faces as little-endian bytes, checked."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise DinaError(f"{what}: vertices must have shape (n, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3:
        raise DinaError(f"{what}: faces must have shape (m, 3) (triangles), got {f.shape}")
    if f.size and not np.issubdtype(f.dtype, np.integer):
        raise DinaError(f"{what}: faces must be integer vertex indices, got {f.dtype}")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise DinaError(
            f"{what}: a face refers to vertex {int(f.max()) if f.max() >= len(v) else int(f.min())}; "
            f"the mesh has vertices 0 to {len(v) - 1}"
        )
    return (
        np.ascontiguousarray(v, dtype="<f8").tobytes(),
        np.ascontiguousarray(f, dtype="<u4").tobytes(),
    )


def _as_mesh(what: str, mesh: Any, faces: Any = None) -> Union[str, Tuple[bytes, bytes]]:
    """A path (or builtin:NAME) as it is, or a mesh's arrays as bytes."""
    if isinstance(mesh, (str, os.PathLike)) and faces is None:
        return os.fspath(mesh)
    if faces is not None:
        return _mesh_arrays(what, mesh, faces)
    if hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        return _mesh_arrays(what, mesh.vertices, mesh.faces)
    if isinstance(mesh, (tuple, list)) and len(mesh) == 2:
        return _mesh_arrays(what, mesh[0], mesh[1])
    raise DinaError(f"{what}: give a mesh file's path, builtin:NAME, (vertices, faces) or an object with .vertices and .faces")


def _vertices(b: bytes) -> np.ndarray:
    return np.frombuffer(b, dtype="<f8").reshape(-1, 3).copy()


def _indices(b: bytes, width: int = 3) -> np.ndarray:
    return np.frombuffer(b, dtype="<u4").reshape(-1, width).astype(np.int64)


def _rows(m: Optional[ArrayLike], what: str) -> Optional[List[float]]:
    if m is None:
        return None
    a = np.asarray(m, dtype=np.float64)
    if a.shape != (4, 4):
        raise DinaError(f"{what}: a 4x4 matrix, got shape {a.shape}")
    return [float(x) for x in a.reshape(-1)]


# A tiny TOML writer: the demo's tables are one or two levels of numbers, strings and lists.
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, np.ndarray):
        return _toml_value(v.tolist())
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise DinaError(f"setting value {v!r}: a number, string, boolean or list")


def _toml(tables: Mapping[str, Mapping[str, Any]]) -> str:
    out = []
    for name, table in tables.items():
        plain = {k: v for k, v in table.items() if not isinstance(v, Mapping)}
        out.append(f"[{name}]")
        out += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in plain.items()]
        for k, sub in table.items():
            if isinstance(sub, Mapping):
                out.append(f"[{name}.{k}]")
                out += [f"{json.dumps(kk)} = {_toml_value(vv)}" for kk, vv in sub.items()]
    return "\n".join(out) + "\n"


def _nested(settings: Optional[Mapping[str, Any]]) -> Dict[str, Dict[str, Any]]:
    """{"rina.restarts": 3} or {"rina": {"restarts": 3}} as {"rina": {"restarts": 3}}."""
    out: Dict[str, Dict[str, Any]] = {}
    for key, value in (settings or {}).items():
        if isinstance(value, Mapping):
            out.setdefault(key, {}).update(value)
        elif "." in key:
            section, field = key.split(".", 1)
            out.setdefault(section, {})[field] = value
        else:
            raise DinaError(f"setting {key}: write SECTION.FIELD (for example rina.restarts)")
    return out


class Hand:
    """A hand model for a hand anchor: ``Hand.builtin()``, or ``Hand.load(path)`` for a hand
    ``.json`` file (skinned-hand/1, or an UmeTrack model such as HOT3D's
    ``umetrack_hand_user_profile.json``) or a MANO ``.pkl`` model (with ``betas``,
    ``pca_components`` and ``pose_space`` as in demo files)."""

    def __init__(self, keys: Dict[str, Any]):
        self._keys = keys

    @staticmethod
    def builtin(side: Optional[str] = None) -> "Hand":
        keys: Dict[str, Any] = {"hand": "builtin"}
        if side is not None:
            keys["side"] = side
        return Hand(keys)

    @staticmethod
    def load(
        path: Union[str, os.PathLike],
        *,
        side: Optional[str] = None,
        betas: Optional[Sequence[float]] = None,
        pca_components: Optional[int] = None,
        pose_space: Optional[str] = None,
    ) -> "Hand":
        path = os.path.abspath(os.fspath(path))
        if not os.path.isfile(path):
            raise DinaError(f"{path}: no such hand file; give a hand .json (skinned-hand/1 or UmeTrack) or a MANO .pkl file")
        keys: Dict[str, Any] = {"hand": path}
        for k, v in [("side", side), ("betas", betas), ("pca_components", pca_components), ("pose_space", pose_space)]:
            if v is not None:
                keys[k] = [float(b) for b in v] if k == "betas" else v
        return Hand(keys)

    def __repr__(self) -> str:
        return f"dina.Hand({self._keys['hand']})"


class Demo:
    """A demo interaction: the anchor (a ``Hand`` or a rigid mesh), the source it holds, their
    world transforms, the hand's joint angles (``pose``, degrees by dof name) and the method's
    settings (``{"rina.restarts": 3}``, as in a demo file's tables). ``Demo.load(path)`` reads a
    demo file. Meshes are paths, ``builtin:NAME``, ``(vertices, faces)`` or trimesh objects."""

    def __init__(
        self,
        anchor: Union[Hand, MeshLike],
        source: MeshLike,
        *,
        anchor_transform: Optional[ArrayLike] = None,
        source_transform: Optional[ArrayLike] = None,
        pose: Optional[Mapping[str, float]] = None,
        settings: Optional[Mapping[str, Any]] = None,
        name: str = "python demo",
        _native: Any = None,
    ):
        if _native is not None:
            self._native = _native
            return
        meshes = []
        tables: Dict[str, Dict[str, Any]] = {}

        def place(role: str, mesh: Any, transform: Optional[ArrayLike]) -> Dict[str, Any]:
            table: Dict[str, Any] = {}
            given = _as_mesh(role, mesh)
            if isinstance(given, str):
                table["mesh"] = given if given.startswith("builtin:") else os.path.abspath(given)
            else:
                # The text names a placeholder; the arrays replace it (parse_demo).
                table["mesh"] = "builtin:ball"
                meshes.append((role, given[0], given[1]))
            rows = _rows(transform, f"{role}_transform")
            if rows is not None:
                table["transform"] = [rows[i : i + 4] for i in range(0, 16, 4)]
            return table

        if isinstance(anchor, Hand):
            a = dict(anchor._keys)
            rows = _rows(anchor_transform, "anchor_transform")
            if rows is not None:
                a["transform"] = [rows[i : i + 4] for i in range(0, 16, 4)]
            if pose:
                a["pose"] = {str(k): float(v) for k, v in pose.items()}
            tables["anchor"] = a
        else:
            if pose:
                raise DinaError("pose: only a hand anchor has joint angles")
            tables["anchor"] = place("anchor", anchor, anchor_transform)
        tables["source"] = place("source", source, source_transform)
        for section, fields in _nested(settings).items():
            if section in ("anchor", "source"):
                raise DinaError(f"settings: {section} is given by the arguments, not a setting")
            tables.setdefault(section, {}).update(fields)
        self._native = _dina.parse_demo(_toml(tables), os.path.abspath(name), meshes)

    @staticmethod
    def load(path: Union[str, os.PathLike]) -> "Demo":
        """Reads a demo file (TOML, see docs/commands.md), as ``dina run DEMO`` does."""
        return Demo(None, None, _native=_dina.load_demo(os.fspath(path)))

    def with_settings(self, settings: Mapping[str, Any]) -> "Demo":
        """A copy with settings changed: ``{"rina.restarts": 3, "dina.iterations": 100}``."""
        flat = [f"{s}.{k}={_toml_value(v)}" for s, fields in _nested(settings).items() for k, v in fields.items()]
        return Demo(None, None, _native=self._native.with_settings(flat))

    @property
    def path(self) -> str:
        return self._native.path

    @property
    def is_hand(self) -> bool:
        return self._native.is_hand

    @property
    def settings(self) -> Dict[str, Any]:
        """The method's settings: interface, objective, rina, dina and preset."""
        return json.loads(self._native.settings_json())

    def __repr__(self) -> str:
        return repr(self._native)


class Interface:
    """A demo's interface (paper section 3.1): the surface samples, the IBS (its vertices,
    triangles and, per Voronoi face, the anchor and source samples it separates) and the ITF
    (the anchor samples whose cells share a face with a source sample's, with their distances to
    the source)."""

    def __init__(self, raw: Dict[str, bytes]):
        self.itf_indices: np.ndarray = np.frombuffer(raw["itf_indices"], dtype="<u4").astype(np.int64)
        self.itf_points: np.ndarray = _vertices(raw["itf_points"])
        self.itf_distances: np.ndarray = np.frombuffer(raw["itf_distances"], dtype="<f8").copy()
        self.itf_closest: np.ndarray = _vertices(raw["itf_closest"])
        self.anchor_samples: np.ndarray = _vertices(raw["anchor_samples"])
        self.source_samples: np.ndarray = _vertices(raw["source_samples"])
        self.ibs_vertices: np.ndarray = _vertices(raw["ibs_vertices"])
        self.ibs_triangles: np.ndarray = _indices(raw["ibs_triangles"])
        self.ibs_pairs: np.ndarray = _indices(raw["ibs_pairs"], 2)

    def __len__(self) -> int:
        return len(self.itf_indices)

    def __repr__(self) -> str:
        return f"dina.Interface({len(self)} ITF points, IBS of {len(self.ibs_triangles)} triangles)"


class Result:
    """An analogy's result. ``report`` is the JSON document of ``dina run --output`` (as a
    dict); the properties read it. ``vertices``/``faces``: the final anchor (DINA's hand, or
    RINA's anchor), world coordinates; ``rina_vertices``/``rina_faces``: where RINA put it;
    ``target_vertices``/``target_faces``: the target as used (world coordinates)."""

    def __init__(self, raw: Dict[str, Any]):
        self.report: Dict[str, Any] = json.loads(raw["report"])
        self.vertices: np.ndarray = _vertices(raw["vertices"])
        self.faces: np.ndarray = _indices(raw["faces"])
        self.rina_vertices: np.ndarray = _vertices(raw["rina_vertices"])
        self.rina_faces: np.ndarray = _indices(raw["rina_faces"])
        self.target_vertices: np.ndarray = _vertices(raw["target_vertices"])
        self.target_faces: np.ndarray = _indices(raw["target_faces"])
        self.warnings: List[str] = list(raw["warnings"])

    @property
    def anchor_transform(self) -> np.ndarray:
        """The anchor's world transform after RINA (4x4): the demo's placement composed with T."""
        return np.array(self.report["anchor_transform"], dtype=np.float64)

    @property
    def rigid_transform(self) -> np.ndarray:
        """T, the rigid map RINA applies to the anchor as placed in the demo (4x4)."""
        return np.array(self.report["rigid_transform"], dtype=np.float64)

    @property
    def hand_transform(self) -> Optional[np.ndarray]:
        """The hand's final world placement after DINA (4x4), or None without DINA."""
        d = self.report.get("dina")
        return None if d is None else np.array(d["hand_transform"], dtype=np.float64)

    @property
    def hand(self) -> Optional[Dict[str, Any]]:
        """The final hand in its own terms (joint angles, or MANO's PCA, axis-angle, translation
        and betas): DINA's, else RINA's; None for a rigid anchor."""
        d = self.report.get("dina")
        return d["hand"] if d is not None else self.report.get("rina_hand")

    @property
    def keypoints(self) -> Optional[Dict[str, Any]]:
        """The 21 hand keypoints of the demo, RINA and DINA, in MANO and OpenPose order."""
        return self.report.get("keypoints")

    @property
    def restarts(self) -> List[Dict[str, Any]]:
        """Every RINA restart: its loss terms, iterations and why it stopped."""
        return self.report["restarts"]

    @property
    def chosen_restart(self) -> int:
        return self.report["chosen_restart"]

    @property
    def dina(self) -> Optional[Dict[str, Any]]:
        """DINA's loss terms before and after, iterations and final pose, or None."""
        return self.report.get("dina")

    @property
    def scores(self) -> Dict[str, Optional[Dict[str, Any]]]:
        """The paper's metrics (section 4.1) against the demo: {"rina": ..., "dina": ...}."""
        return self.report["scores"]

    @property
    def timings(self) -> Dict[str, float]:
        """Milliseconds per phase (load, itf, rina, dina, score) and the total."""
        return self.report["timings_ms"]

    def __repr__(self) -> str:
        s = self.scores.get("dina") or self.scores.get("rina") or {}
        return f"dina.Result(F1 {s.get('f1')}, penetration {s.get('penetration_cm3')} cm^3)"


def builtin_mesh(name: str) -> Tuple[np.ndarray, np.ndarray]:
    """A built-in object's (vertices, faces), as ``builtin:NAME`` in demo files."""
    v, f = _dina.builtin_mesh(name)
    return _vertices(v), _indices(f)


def builtin_names() -> List[str]:
    return list(_dina.builtin_names())


def itf(demo: Demo) -> Interface:
    """The demo's interface (IBS and ITF), as ``dina itf`` computes it (cached by content)."""
    return Interface(_dina.itf(demo._native))


def _whole(name: str, value: Optional[int], low: int, high: int) -> None:
    """A count or seed given as a whole number in [low, high], or a DinaError that names it."""
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise DinaError(f"{name} = {value!r}: must be an int from {low} to {high}")
    if not low <= int(value) <= high:
        raise DinaError(f"{name} = {value}: must be from {low} to {high}")


def run(
    demo: Demo,
    target_vertices: MeshLike,
    target_faces: Optional[ArrayLike] = None,
    target_transform: Optional[ArrayLike] = None,
    seed: Optional[int] = None,
    preset: Optional[str] = None,
    record: Optional[Union[str, os.PathLike]] = None,
    *,
    variant: str = "dina",
    score: str = "all",
    threads: Optional[int] = None,
    target_name: Optional[str] = None,
) -> Result:
    """The analogy of ``demo`` on a target: RINA, then DINA for a hand, and the scores.

    The target is ``(target_vertices, target_faces)`` arrays, or ``target_vertices`` alone as
    a mesh file's path, ``builtin:NAME`` or a trimesh object; ``target_transform`` places it
    (4x4). ``seed`` (default: the demo's), ``preset`` ("paper" or "ours"), ``variant`` (as
    ``dina eval`` names them) and ``score`` ("none", "fast", "all") are ``dina run``'s flags;
    ``record="x.rrd"`` writes the recording ``dina run --record`` writes. ``threads`` runs this
    analogy on its own pool of that many threads (default: all cores); results do not depend
    on it. Loader warnings are issued as Python warnings and kept in ``Result.warnings``."""
    given = _as_mesh("target", target_vertices, target_faces)
    _whole("seed", seed, 0, 2**64 - 1)
    _whole("threads", threads, 1, 2**64 - 1)
    if target_name is None:
        target_name = given if isinstance(given, str) else "target (given as arrays)"
    raw = _dina.run(
        demo._native,
        given,
        target_name,
        _rows(target_transform, "target_transform"),
        seed,
        preset,
        variant,
        score,
        None if record is None else os.fspath(record),
        threads,
    )
    result = Result(raw)
    for w in result.warnings:
        _warnings.warn(w, stacklevel=2)
    return result


def eval(
    manifest: Union[str, os.PathLike],
    out: Union[str, os.PathLike],
    *,
    shard: Optional[str] = None,
    no_cache: bool = False,
    keep_meshes: bool = False,
    progress: bool = False,
) -> Dict[str, Any]:
    """The evaluation of a manifest, as ``dina eval MANIFEST --out OUT`` runs it (the same
    engine, so the same ``results.jsonl``, keys and tables; see docs/commands.md for the
    manifest). Jobs already in ``OUT/results.jsonl`` are not run again, so a second call resumes.

    ``shard`` is ``dina eval --shard`` ("K/N" or "slurm"); ``no_cache`` ignores the interface
    cache folder; ``keep_meshes`` keeps each job's result mesh in ``OUT/meshes/``; ``progress``
    prints a line on stderr as each job finishes. Returns a dict: ``rows`` (one dict a variant,
    the columns of ``table.csv``, ``None`` for a mean over no defined run), ``markdown`` (the
    text of ``table.md``), ``out`` and ``results`` (the folder and file written), ``jobs_run``
    and ``jobs_done_before``, ``failed`` ((key, error) of the jobs that failed; a call again
    tries them again), ``notes``; the warnings are also issued as Python warnings."""
    raw = _dina.eval(os.fspath(manifest), os.fspath(out), shard, no_cache, keep_meshes, progress)
    for w in raw["warnings"]:
        _warnings.warn(w, stacklevel=2)
    return raw
