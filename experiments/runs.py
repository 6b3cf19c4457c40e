"""One run of an experiment: solve, measure, and the files that keep it.

A run directory holds ``manifest.json`` (versions, commit, config digest), ``config.toml`` (the
config it ran) and ``runs/<id>.json`` + ``runs/<id>.npz`` per run. The JSON holds the run's
metadata, the solver's result and the scenario's metrics (SI units, rad); the NPZ holds the
arrays: the solution ``x``, the solver's history (``history_*``; a hybrid's IPOPT stage as
``ipopt_history_*``), the trajectory (:class:`trajopt.trajectory.Trajectory` fields), per-pair
clearances (m), joint torques (N·m), the arms' joint points and the goal positions (m, Σ_I).

Files are written to a temporary name and renamed, NPZ first, so a JSON file exists only for a
finished, complete run. Only the process that gathers results writes files. On resume every run
file is checked (the JSON parses and has a run's fields, the NPZ opens and holds its arrays); a
damaged run is done again, and readers name the damaged file.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import socket
import traceback
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

import solvers
from experiments.config import RunSpec, run_id
from experiments.scenario_tables import from_table
from problems.analysis import Analysis
from problems.target import Target
from trajopt import blas, cpu
from trajopt import pinocchio_reference as ref
from trajopt.codegen import CASADI_LOCK
from trajopt.trajectory import Trajectory

SOURCES = ("trajopt", "problems", "solvers", "experiments", "pyproject.toml")
RECORD_FIELDS = {"id": str, "experiment": str, "scenario": str, "solver": str, "state": str}
DONE_FIELDS = {"result": dict, "metrics": dict, "geometry": dict}
ARRAYS = ("x", "t", "theta", "control_points", "tf")  # in the NPZ of every finished run
SPEC_FIELDS = ("scenario", "scenario_options", "solver", "solver_type", "solver_options",
               "seed")
_kept: dict[str, object] = {}  # problems and solvers of this process, by key


def _once(key: str, make: Callable[[], object]) -> object:
    """``make()`` the first time ``key`` is asked for in this process, by one thread (the
    threads of a Dask worker share it), under CasADi's lock: building a problem or solver builds
    CasADi graphs; later calls return that object."""
    with CASADI_LOCK:
        if key not in _kept:
            _kept[key] = make()
        return _kept[key]


def problem_of(scenario: str, options: dict, threads: int | None = None):
    """The scenario's problem (bundled, or defined by its config table), built once per process
    (compiled kernels load from the cache)."""
    options = {"threads": threads, **options} if threads else dict(options)
    key = json.dumps(["problem", scenario, options], sort_keys=True)
    return _once(key, lambda: from_table(scenario, options))


def solver_of(spec: RunSpec, problem) -> object:
    """The run's solver, kept per process and problem so IPOPT builds its nlpsol once."""
    key = json.dumps(["solver", spec.solver_type, spec.solver_options, id(problem)],
                     sort_keys=True)
    return _once(key, lambda: solvers.make(spec.solver_type, **spec.solver_options))


def prepare(scenario: str, options: dict, ipopt: list[dict], jacobian: bool = False,
            threads: int | None = None) -> None:
    """Build (or load from the cache) the scenario's kernels, the IPOPT derivatives and (with
    ``jacobian``) the batched exact Jacobian that the runs will need, so that parallel runs do
    not compile the same code twice. An error is left to the runs, which fail with it and record
    it."""
    try:
        with CASADI_LOCK:  # the threads of a Dask worker build one scenario at a time
            problem = problem_of(scenario, options, threads)
            problem.evaluate(problem.lower[None, :])
            if jacobian and problem.has_jacobian:
                problem.jacobian(problem.lower[None, :])
            for settings in ipopt:
                solvers.Ipopt(**settings).prepare(problem)
    except Exception:  # noqa: BLE001 (each run of the scenario records the error)
        pass


def execute(spec: RunSpec, experiment: str, threads: int | None = None) -> tuple[dict, dict]:
    """Run ``spec`` in this process: ``(record, arrays)``. An exception in the solve or the
    measurement gives a record with ``state = "failed"`` and the traceback, not an exception."""
    record = {"id": spec.id, "experiment": experiment, "scenario": spec.scenario,
              "scenario_options": spec.scenario_options, "solver": spec.solver,
              "solver_type": spec.solver_type, "solver_options": spec.solver_options,
              "seed": spec.seed, "host": socket.gethostname(), "pid": os.getpid(),
              "started": now()}
    try:
        if not blas.state()["pinned"]:  # e.g. a Dask worker that loaded numpy first
            raise RuntimeError(f"this process's numpy runs other OpenBLAS kernels than "
                               f"{blas.CORETYPE}; start it with OPENBLAS_CORETYPE="
                               f"{blas.CORETYPE} in its environment")
        problem = problem_of(spec.scenario, spec.scenario_options, threads)
        result = solver_of(spec, problem).solve(problem, seed=spec.seed)
        record["result"] = {k: getattr(result, k) for k in (
            "f", "violation", "feasible", "success", "status", "message", "nit", "nfev",
            "njev", "wall_time")}
        analysis = problem.analyse(result.x)
        record["metrics"] = analysis.metrics
        record["replay"] = replay(problem, analysis.trajectory)
        arrays = {"x": result.x, **measure(problem, analysis)}
        if "clearances" in arrays:  # d_min is checked at check_times; this is every node
            record["metrics"]["d_min_nodes"] = float(arrays["clearances"].min())
        arrays.update({f"history_{k}": np.asarray(v) for k, v in result.history.items()})
        stage = result.info.get("ipopt")
        if stage is not None:
            arrays.update({f"ipopt_history_{k}": np.asarray(v) for k, v in stage.history.items()})
            record["result"]["ipopt_status"] = stage.status
            record["result"]["kept"] = result.info["kept"]
        record["geometry"] = geometry(problem)
        record["state"] = "done"
    except Exception:  # noqa: BLE001 (a failed run is recorded, the sweep goes on)
        record["state"] = "failed"
        record["error"] = traceback.format_exc()
        arrays = {}
    record["finished"] = now()
    return _plain(record), arrays


def geometry(problem) -> dict:
    """What the figures draw and check a run against, besides its arrays: clearance pairs,
    d_safe (m), check times, base box half extents (m), checked links, arms, objective."""
    sc, o = problem.scenario, problem.options
    return {"pair_names": list(problem.pair_names), "d_safe": o.d_safe,
            "check_times": o.check_times, "phi_f_max": o.phi_f_max,
            "reactionless": sc.reactionless, "capsule_radius": sc.capsule_radius,
            "base_half": None if sc.base_box is None else list(sc.base_box),
            "capsule_links": list(sc.capsule_links), "arms": [a.name for a in problem.robot.arms],
            "objective": sc.objective, "formulation": o.formulation,
            "target": target_geometry(problem)}


def target_geometry(problem) -> dict | None:
    """A target's boxes (Σ_T), its clearance rows and its approach corridor; None without a
    target."""
    task = problem.scenario.task
    if not isinstance(task, Target):
        return None
    obstacles = problem.transcription.obstacles
    return {"boxes": [{"half": list(b.half), "center": list(b.center),
                       "rotation": [list(r) for r in b.rotation], "name": b.name,
                       "checked": b.checked} for b in task.boxes],
            "rows": [] if obstacles is None else list(obstacles.names),
            "corridor": task.corridor, "corridor_links": task.corridor_links}


def replay(problem, traj: Trajectory) -> dict[str, float]:
    """The plan replayed independently by Pinocchio, against its CasADi rollout ``traj``.

    ``kinematic_*``: θ(t) followed with zero momentum (Pinocchio's centroidal map, solve_ivp);
    it checks the model. ``dynamic_*``: Pinocchio's forward dynamics (ABA) driven open loop by
    the inverse-dynamics torques; physically meaningful, but an open-loop free-floating system
    amplifies integration error exponentially, so on motions of minutes it measures that
    amplification rather than the model. Distances in m (largest end-effector difference at
    t_f), angles in rad (base attitude). Empty for a fixed base.
    """
    if problem.options.base == "fixed":
        return {}
    robot = problem.robot
    motion = problem.transcription.bezier.motion(traj.control_points, traj.tf)
    quat = ref.replay_kinematics(robot, motion, traj.tf)
    base = ref.base_pose_from_com(robot, traj.theta[-1], quat,
                                  ref.system_com(robot, traj.theta[0]))
    ee_kinematic, _ = ref.ee_poses(robot, traj.theta[-1], quat, base)
    dynamic = ref.replay_dynamics(robot, motion, traj.tf, traj.theta[0], rtol=1e-10,
                                  atol=1e-11)

    def turn(q: np.ndarray) -> float:
        return float((Rotation.from_quat(q, scalar_first=True).inv()
                      * Rotation.from_quat(traj.base_quat[-1], scalar_first=True)).magnitude())

    return {"kinematic_ee_pos_m": float(np.abs(ee_kinematic - traj.ee_pos[-1]).max()),
            "kinematic_attitude_rad": turn(quat),
            "dynamic_ee_pos_m": float(np.abs(dynamic["ee_pos"] - traj.ee_pos[-1]).max()),
            "dynamic_attitude_rad": turn(dynamic["base_quat"])}


def measure(problem, analysis: Analysis) -> dict[str, np.ndarray]:
    """The arrays of a solution's analysis that the figures draw (SI units, Σ_I)."""
    robot, traj = problem.robot, analysis.trajectory
    out = {k: np.asarray(v) for k, v in traj.__dict__.items() if v is not None}
    out["tf"] = np.float64(traj.tf)
    if analysis.clearances is not None:
        out["clearances"] = analysis.clearances
    out["torques"] = analysis.torques
    out["arm_points"] = np.array([ref.arm_points(robot, th, q, r) for th, q, r in
                                  zip(traj.theta, traj.base_quat, traj.base_pos, strict=True)])
    out["goal_pos"] = np.array([[g[0] for g in problem.goal_frames(t)] for t in traj.t])
    out["goal_rot"] = np.array([g[1] for g in problem.goal_frames(traj.tf)])
    if isinstance(problem.scenario.task, Target):
        poses = [problem.scenario.task.pose(t) for t in traj.t]
        out["target_rot"] = np.array([rot for rot, _ in poses])
        out["target_pos"] = np.array([pos for _, pos in poses])
        near = problem.target_clearances(traj)
        if near is not None:
            out["target_clearances"] = near
    out["joint_lower"], out["joint_upper"] = robot.lower, robot.upper
    out["vel_limit"], out["acc_limit"] = robot.vel_limit, robot.acc_limit
    return out


def store(run_dir: Path, record: dict, arrays: dict) -> None:
    """Write a run's NPZ, then its JSON, each atomically (temporary name, then rename); the
    JSON is sealed (:func:`seal`) with the SHA-256 of the NPZ's ``x``."""
    runs = run_dir / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    if arrays:
        atomic_write(runs / f"{record['id']}.npz", lambda f: np.savez_compressed(f, **arrays))
    write_json(runs / f"{record['id']}.json",
               seal(record, x_digest(arrays["x"]) if "x" in arrays else None))


def x_digest(x: np.ndarray) -> str:
    """SHA-256 of a solution's float64 bytes (little-endian), as a run record holds it."""
    return hashlib.sha256(np.asarray(x, dtype="<f8").tobytes()).hexdigest()


def _content_digest(record: dict) -> str:
    """SHA-256 of a record's canonical JSON (sorted keys, no spaces), ``digest`` left out."""
    body = {k: v for k, v in record.items() if k != "digest"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":"),
                                     allow_nan=False).encode()).hexdigest()


def seal(record: dict, x_sha256: str | None) -> dict:
    """The record with ``x_sha256`` (its NPZ's solution; None without arrays) and ``digest``
    (of its own content), so that a file edited by hand, or arrays swapped, are found."""
    sealed = {**record, "x_sha256": x_sha256}
    return {**sealed, "digest": _content_digest(sealed)}


def write_json(path: Path, data: dict) -> None:
    """``data`` as indented, strict JSON (no NaN), written atomically."""
    atomic_write(path, lambda f: f.write(json.dumps(data, indent=1, allow_nan=False).encode()))


def read_json(path: Path) -> dict:
    """A JSON object from ``path``; a ValueError naming the file if it is damaged."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: damaged or unreadable JSON file ({error})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def read_record(path: Path) -> dict:
    """The run record in ``path``, checked: a ValueError naming the file and the field."""
    record = read_json(path)
    fields = {**RECORD_FIELDS, **(DONE_FIELDS if record.get("state") == "done" else {})}
    for name, kind in fields.items():
        if not isinstance(record.get(name), kind):
            raise ValueError(f"{path}: not a run record: field {name!r} must be a "
                             f"{kind.__name__}, got {record.get(name)!r}")
    if record["id"] != path.stem:
        raise ValueError(f"{path}: not a run record: its id {record['id']!r} is not the file's "
                         "name")
    if "digest" not in record:
        raise ValueError(f"{path}: an unsealed run record (no digest): made by an older "
                         "version or by hand; `trajopt run` with its config does the run again")
    if record["digest"] != _content_digest(record):
        raise ValueError(f"{path}: edited after the run: its content does not match its digest; "
                         "`trajopt run` with its config does the run again")
    return record


def intact_arrays(path: Path, x_sha256: str | None = None) -> bool:
    """Whether the NPZ ``path`` opens, every array (``ARRAYS`` among them) reads back and, when
    given, its ``x`` has the SHA-256 ``x_sha256`` (the record's)."""
    try:
        with np.load(path) as data:
            arrays = {name: data[name] for name in data.files}  # reading checks the zip's CRC
    except Exception:  # noqa: BLE001 (BadZipFile, EOFError, OSError, ValueError, ...)
        return False
    return set(ARRAYS) <= set(arrays) and (x_sha256 is None or
                                           x_digest(arrays["x"]) == x_sha256)


def finished(run_dir: Path) -> dict[str, dict]:
    """Records of the finished runs in ``run_dir``: state ``done``, a valid JSON record and an
    intact NPZ. Anything else (damaged, partial, foreign) is not finished and is done again."""
    out = {}
    for path in sorted((run_dir / "runs").glob("*.json")):
        try:
            record = read_record(path)
        except ValueError:
            continue
        if record["state"] == "done" and intact_arrays(path.with_suffix(".npz"),
                                                       record.get("x_sha256")):
            out[record["id"]] = record
    return out


def damage(run_dir: Path, run_id: str) -> str | None:
    """Why the files of run ``run_id`` are not a finished run, naming the file; None when the
    run has no files or is finished."""
    path = Path(run_dir) / "runs" / f"{run_id}.json"
    if not path.is_file():
        return None
    try:
        record = read_record(path)
    except ValueError as error:
        return str(error)
    if record["state"] != "done":
        return f"{path}: the run failed"
    if not intact_arrays(path.with_suffix(".npz"), record.get("x_sha256")):
        return (f"{path.with_suffix('.npz')}: missing, damaged or incomplete arrays, or a "
                "solution other than its record's")
    return None


def foreign(run_dir: Path, specs: list[RunSpec]) -> Path | None:
    """The first valid run file in ``run_dir`` that is not one of ``specs`` as they are now (its
    solver or scenario options differ), or None."""
    wanted = {spec.id: _plain({k: getattr(spec, k) for k in SPEC_FIELDS}) for spec in specs}
    for path in sorted((run_dir / "runs").glob("*.json")):
        try:
            record = read_record(path)
        except ValueError:
            continue  # damaged: done again
        if wanted.get(record["id"]) != {k: record.get(k) for k in SPEC_FIELDS}:
            return path
    return None


def records(run_dir: Path) -> list[dict]:
    """Every run record in ``run_dir`` (done and failed), in file-name order; a ValueError
    naming a damaged or foreign file."""
    return [read_record(p) for p in sorted((Path(run_dir) / "runs").glob("*.json"))]


def checked_records(run_dir: Path) -> tuple[list[dict], list[str]]:
    """The run records of ``run_dir`` that can be trusted, and why each other file was left
    out: a damaged, edited or unsealed record; a finished run whose arrays are damaged or hold
    another solution (arrays that were not kept, as in ``results/``, leave the JSON usable); a
    record of another config than the run directory's (its manifest's digest) or of no run of
    it (a stray copy: its id is not its own fields' or not among the manifest's ``run_ids``)."""
    run_dir = Path(run_dir)
    manifest = read_json(run_dir / "manifest.json") if (run_dir / "manifest.json").is_file() \
        else {}
    wanted = set(manifest.get("run_ids", [])) or None
    digest = manifest.get("config_digest")
    kept, flagged = [], []
    for path in sorted((run_dir / "runs").glob("*.json")):
        try:
            record = read_record(path)
        except ValueError as error:
            flagged.append(str(error))
            continue
        own = run_id(record["scenario"], record["solver"], record.get("seed"))
        if record["id"] != own or (wanted is not None and record["id"] not in wanted):
            flagged.append(f"{path}: not a run of {run_dir / 'config.toml'}")
        elif digest and record.get("config_digest") != digest:
            flagged.append(f"{path}: made for another config (digest "
                           f"{record.get('config_digest')!r}, the manifest's {digest!r})")
        elif record["state"] == "done" and path.with_suffix(".npz").exists() and \
                not intact_arrays(path.with_suffix(".npz"), record.get("x_sha256")):
            flagged.append(f"{path.with_suffix('.npz')}: damaged or incomplete arrays, or a "
                           "solution other than its record's")
        else:
            kept.append(record)
    return kept, flagged


def arrays_of(run_dir: Path, run_id: str) -> dict[str, np.ndarray]:
    """The arrays of a finished run; a ValueError naming the file if it is damaged."""
    path = Path(run_dir) / "runs" / f"{run_id}.npz"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no arrays for run {run_id!r}")
    try:
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    except Exception as error:  # noqa: BLE001 (BadZipFile, EOFError, OSError, ...)
        raise ValueError(f"{path}: damaged run file ({type(error).__name__}: {error}); "
                         "`trajopt run` with its config does the run again") from None


def versions() -> dict:
    """Versions of Python, the numerical libraries and IPOPT, and the source commit."""
    import casadi
    import pinocchio
    import scipy

    lib = Path(casadi.__file__).parent
    ipopt = sorted(p.name.removeprefix("libipopt.so.") for p in lib.glob("libipopt.so.*.*.*"))
    return {"python": platform.python_version(), "casadi": casadi.__version__,
            "pinocchio": pinocchio.__version__, "ipopt": ipopt[-1] if ipopt else None,
            "numpy": np.__version__, "scipy": scipy.__version__,
            "platform": platform.platform(), "processor": cpu.model(), "cpus": os.cpu_count(),
            "simd": cpu.simd(), "blas": blas.state(), **_commit()}


def _commit() -> dict:
    import subprocess

    root = Path(__file__).resolve().parent.parent

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                                 text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    # dirty: the code that runs differs from the commit (results being rewritten do not count)
    status = git("status", "--porcelain", "--untracked-files=no", "--", *SOURCES)
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


def atomic_write(path: Path, write: Callable) -> None:
    """Write ``path`` by ``write(file)`` into a temporary file, then rename it over ``path``."""
    partial = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(partial, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


def now() -> str:
    """The UTC time, ISO 8601, to the second."""
    return datetime.now(UTC).isoformat(timespec="seconds")


def _plain(value):
    """JSON-safe copy: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
