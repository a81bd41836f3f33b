"""Which ground-truth surface a mission leaves unmatched (O-Comp misses), and why.

    .venv/bin/python benchmarks/diagnose_ocomp.py --size medium --seed 3 \\
        --config configs/thorough-reconstruction.toml [--method ours] [--out out/diag]

Runs one lockstep mission (4 robots, MDMTSP assigner; or loads it from ``--out`` when it was run
before: ``<out>/<size><seed>-<method>-<profile>.npz`` holds the object clouds and every reconstruction
task's viewpoint) and classifies every ground-truth sample farther than tau (5 cm) from its object's
reconstruction:

* normal facing down (n_z < -0.5), up (n_z > 0.5) or sideways, from the mesh triangle the sample lies on;
* height band (0-0.3, 0.3-0.6, 0.6-1.0, 1.0-1.4, > 1.4 m);
* object category;
* gap: the distance from the sample along its normal to the first surface it meets (< 0.2 m = narrow);
* reachable: whether some camera pose could see it -- positions q + d * v for v within 70 deg of the
  normal and d in [hand min range, hand max range], in free space, with a clear ray to q, and a reachable
  floor cell (the ground truth's robot-centre set) within arm reach horizontally -- for the arm's current
  height range and for wider ones (``--heights``), so a body limit shows up as the share it would open.

Prints the missed share (of all ground-truth samples, i.e. O-Comp points) per class, and what share of the
missed samples some camera within each height range could see. Everything from the scene's mesh; no
planner code is involved beyond the mission itself.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from asyncscan.config import load_toml

TAU = 0.05
HEIGHT_BANDS = (0.0, 0.3, 0.6, 1.0, 1.4, 10.0)


def run_mission(size: str, seed: int, method: str, config: str | None, robots: int, out: Path) -> Path:
    """One lockstep mission; saves the clouds and the reconstruction viewpoints (returns the npz path)."""
    from sim_agents.lockstep import LockstepConfig, build_lockstep
    from sim_agents.scenes import generate_scene

    profile = Path(config).stem if config else "default"
    path = out / f"{size}{seed}-{method}-{profile}.npz"
    if path.is_file():
        return path
    data = load_toml(config, ("mission", "reconstruction")) if config else {}
    cfg = LockstepConfig(robots=robots, seed=seed, method=method,
                         mission={"assigner": "mdmtsp", **data.get("mission", {})},
                         reconstruction=data.get("reconstruction", {}))
    t0 = time.perf_counter()
    world = build_lockstep(generate_scene(size, seed), cfg, f"diag{seed}", None, 3600.0)
    world.run_until_done(3660.0)
    from center.core.metrics import mission_metrics

    metrics = mission_metrics(world.core, {})
    tasks: dict[str, Any] = {}
    for p in world.paths:
        for t in p.tasks:
            if t.viewpoint is not None:
                tasks[t.id] = (t.target_instance, *t.viewpoint)
    clouds = world.core.objects.clouds()
    out.mkdir(parents=True, exist_ok=True)
    arrays = {f"cloud_{i}": np.asarray(c, dtype=np.float32) for i, c in clouds.items()}
    arrays["viewpoints"] = np.array(list(tasks.values()), dtype=np.float64).reshape(-1, 6)
    summary = {k: metrics[k] for k in ("o_comp", "o_rms", "t_c_min", "explored_fraction")}
    summary["wall_s"] = time.perf_counter() - t0
    summary["objects"] = metrics["objects"]
    np.savez_compressed(path, summary=json.dumps(summary), **arrays)
    save_state(world.core, path.with_suffix(".state.pkl"))
    world.close()
    return path


def save_state(core: Any, path: Path) -> None:
    """The final fused map and every object's scan: what :func:`probe` replays generation on."""
    import pickle

    discs = np.array([(r.x, r.y, core.params.robot_radius_m) for r in core.robots.values()])
    snap = core.map.snapshot(discs, None)
    objs = core.objects
    observations = [(s.instance, s.category, objs.map.points(s.instance), objs.map.normals(s.instance))
                    for s in objs.states.values() if s.points > 0 and s.instance in objs.map.instance_ids()]
    with path.open("wb") as f:
        pickle.dump({"grid": snap.grid, "robot_radius": snap.robot_radius,
                     "planning_resolution": snap.planning_resolution, "observations": observations,
                     "min_points": core.params.recon_min_points, "robot_radius_m": core.params.robot_radius_m}, f)


def sample_normals(scene: Any, points: np.ndarray) -> np.ndarray:
    """Outward normal of the mesh triangle nearest each point."""
    import open3d as o3d

    rc = scene.raycasting_scene()
    ans = rc.compute_closest_points(o3d.core.Tensor(points.astype(np.float32)))
    return ans["primitive_normals"].numpy().astype(np.float64)


def gap_along_normal(scene: Any, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Distance from each point along its normal to the first surface (inf when none)."""
    import open3d as o3d

    rc = scene.raycasting_scene()
    rays = np.concatenate([points + 1e-3 * normals, normals], axis=1).astype(np.float32)
    return rc.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)


def camera_reachable(scene: Any, points: np.ndarray, normals: np.ndarray, reach_cells: np.ndarray,
                     heights: tuple[float, float], arm_reach: float, ranges: tuple[float, float],
                     max_incidence_deg: float = 70.0, n_dirs: int = 48, n_dist: int = 4) -> np.ndarray:
    """Whether some free-space camera within the height range, arm reach and hand range sees each point."""
    import open3d as o3d

    from sim_agents.scenes.exposure import _frames, cone_directions

    rc = scene.raycasting_scene()
    base_tree = cKDTree(reach_cells)
    local = cone_directions(n_dirs, max_incidence_deg)
    dists = np.linspace(ranges[0], ranges[1], n_dist)
    t1, t2 = _frames(normals)
    seen = np.zeros(len(points), dtype=bool)
    for c0 in range(0, len(points), 500):
        sl = slice(c0, c0 + 500)
        p, n, a, b = points[sl], normals[sl], t1[sl], t2[sl]
        dirs = local[None, :, 0:1] * a[:, None] + local[None, :, 1:2] * b[:, None] + local[None, :, 2:3] * n[:, None]
        cams = p[:, None, None, :] + dists[None, None, :, None] * dirs[:, :, None, :]  # (P, D, R, 3)
        shape = cams.shape[:3]
        flat = cams.reshape(-1, 3)
        ok = (flat[:, 2] >= heights[0]) & (flat[:, 2] <= heights[1])
        ok &= base_tree.query(flat[:, :2], k=1, distance_upper_bound=arm_reach)[0] <= arm_reach
        idx = np.flatnonzero(ok)
        if idx.size:
            cpts = o3d.core.Tensor(flat[idx].astype(np.float32))
            free = (rc.compute_occupancy(cpts).numpy() < 0.5) & (rc.compute_distance(cpts).numpy() > 0.05)
            idx = idx[free]
        if idx.size:
            target = np.broadcast_to(p[:, None, None, :], cams.shape).reshape(-1, 3)[idx]
            d = target - flat[idx]
            dist = np.linalg.norm(d, axis=1)
            rays = np.concatenate([flat[idx], d / dist[:, None]], axis=1).astype(np.float32)
            t = rc.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
            hit = t >= dist - 0.01
            vis = np.zeros(flat.shape[0], dtype=bool)
            vis[idx[hit]] = True
            seen[sl] = vis.reshape(shape).any(axis=(1, 2))
    return seen


def diagnose(npz: Path, size: str, seed: int, heights: list[tuple[float, float]], arm_reach: float,
             ranges: tuple[float, float]) -> dict[str, Any]:
    from sim_agents.scenes import generate_scene

    data = np.load(npz)
    summary = json.loads(str(data["summary"]))
    scene = generate_scene(size, seed)
    gt = scene.ground_truth(resolution=0.05, robot_height=1.1, robot_radius=0.3)
    reach_cells = gt.cell_to_world(np.argwhere(gt.reachable))
    cats = {int(o.instance_id): o.category for o in scene.objects}
    rows = []
    for inst, samples in sorted(scene.gt_samples.items()):
        samples = np.asarray(samples, dtype=np.float64)
        key = f"cloud_{inst}"
        rec = data[key] if key in data.files else np.zeros((0, 3))
        missed = (cKDTree(rec).query(samples, k=1)[0] > TAU) if len(rec) else np.ones(len(samples), dtype=bool)
        rows.append((int(inst), cats.get(int(inst), "unknown"), samples, missed))
    all_pts = np.concatenate([r[2] for r in rows])
    normals = sample_normals(scene, all_pts)
    gaps = gap_along_normal(scene, all_pts, normals)
    missed = np.concatenate([r[3] for r in rows])
    cat = np.concatenate([[r[1]] * len(r[2]) for r in rows])
    # every object weighs the same in O-Comp: weight each sample by 100 / (objects * samples of its object)
    weight = np.concatenate([np.full(len(r[2]), 100.0 / (len(rows) * len(r[2]))) for r in rows])
    z = all_pts[:, 2]
    nz = normals[:, 2]
    facing = np.where(nz < -0.5, "down", np.where(nz > 0.5, "up", "side"))
    band = np.digitize(z, HEIGHT_BANDS[1:-1])
    band_names = [f"{HEIGHT_BANDS[i]:.1f}-{HEIGHT_BANDS[i + 1]:.1f} m" for i in range(len(HEIGHT_BANDS) - 1)]
    gapc = np.where(gaps < 0.2, "gap<0.2", np.where(gaps < 0.5, "gap<0.5", "open"))
    mi = np.flatnonzero(missed)
    reach = {}
    for h in heights:
        reach[h] = camera_reachable(scene, all_pts[mi], normals[mi], reach_cells, h, arm_reach, ranges)
    total_missed = float(weight[mi].sum())
    print(f"{npz.name}: O-Comp {summary['o_comp']:.2f} % (this count {100 - total_missed:.2f}), O-RMS "
          f"{summary['o_rms']:.4f} m, T-C {summary['t_c_min']:.2f} min, {len(rows)} objects, "
          f"{len(mi)} of {len(all_pts)} samples missed = {total_missed:.2f} O-Comp points")

    def table(title: str, labels: np.ndarray, order: list[str] | None = None) -> None:
        keys = order if order is not None else sorted(set(labels[mi].tolist()))
        print(f"\n  by {title}: missed O-Comp points | share of that class missed | seeable by a camera at "
              + ", ".join(f"[{a:.2f}, {b:.2f}] m" for a, b in heights))
        for k in keys:
            sel = labels[mi] == k
            allk = labels == k
            if not allk.any():
                continue
            pts = float(weight[mi][sel].sum())
            share = 100.0 * float(weight[mi][sel].sum()) / max(float(weight[allk].sum()), 1e-12)
            seeable = " ".join(f"{100.0 * float(weight[mi][sel & reach[h]].sum()) / max(pts, 1e-12):6.1f} %"
                               for h in heights)
            print(f"    {k:>18}: {pts:6.2f} | {share:5.1f} % | {seeable}")

    table("normal", facing, ["down", "side", "up"])
    table("height", np.array(band_names)[band], band_names)
    table("category", cat)
    table("gap along normal", gapc, ["gap<0.2", "gap<0.5", "open"])
    combo = np.char.add(np.char.add(facing.astype(str), " "), np.array(band_names)[band])
    table("normal x height", combo)
    for h in heights:
        print(f"  seeable missed with heights [{h[0]:.2f}, {h[1]:.2f}]: {float(weight[mi][reach[h]].sum()):.2f} points")
    per_obj = sorted(((100.0 * float(r[3].mean()), r[0], r[1]) for r in rows), reverse=True)[:10]
    print("\n  worst objects (missed % of their samples):",
          ", ".join(f"{i} {c} {m:.1f}" for m, i, c in per_obj))
    return {"missed_points": total_missed, "seeable": {str(h): float(weight[mi][reach[h]].sum()) for h in heights}}


class _OracleCompleter:
    """The ground truth as the completion (per object, picked by the nearest ground-truth object):
    shows what viewpoint selection could do with a perfect completer."""

    def __init__(self, gt: dict[int, np.ndarray], n: int = 4096) -> None:
        rng = np.random.default_rng(0)
        self.gt = {i: np.asarray(p, dtype=np.float64)[rng.choice(len(p), min(n, len(p)), replace=False)]
                   for i, p in gt.items() if len(p)}
        self.owner = np.concatenate([np.full(len(p), i) for i, p in self.gt.items()])
        self.tree = cKDTree(np.vstack(list(self.gt.values())))

    def complete(self, points: np.ndarray) -> np.ndarray:
        owner = self.owner[self.tree.query(points, k=1)[1]]
        return np.vstack([self.gt[int(np.bincount(owner).argmax())], points])


def probe(state_path: Path, size: str, seed: int, overrides: dict[str, Any], body: dict[str, Any],
          completer_name: str = "learned", rounds: int = 1) -> dict[str, Any]:
    """Replay reconstruction-task generation on a saved final state, rendering its tasks, ``rounds`` times.

    Every object of the state is assessed each round (no viewpoint history); each task's frames (its
    ``views``, as the agent takes them) are rendered with the simulated hand camera, the arm clamped as the
    simulated body clamps it, the hit points join their objects' scans (2 cm voxels) and the next round
    generates on those.  Returns the O-Comp points gained (against the saved scans) per round.  A proxy
    of what the tasks add, without driving: TSDF fusion and depth noise are left out.
    """
    import math
    import pickle

    from center.core.objects import make_completer
    from center.generation import ObjectObservation, ReconstructionParams, generate_reconstruction_tasks
    from center.planning import PlanningGrid
    from sim_agents.params import HAND_CAMERA, BodySpec
    from sim_agents.scenes import generate_scene
    from sim_agents.sensors import depth_to_points, hand_camera_pose, render_depth

    with state_path.open("rb") as f:
        st = pickle.load(f)
    scene = generate_scene(size, seed)
    spec_body = BodySpec(**body)
    planning = PlanningGrid.from_occupancy(st["grid"], robot_radius=st["robot_radius"],
                                           coarse_resolution=st["planning_resolution"])
    scans = {int(i): np.asarray(p, dtype=np.float64) for i, _, p, _ in st["observations"]}
    scan_normals = {int(i): np.asarray(n, dtype=np.float64) for i, _, _, n in st["observations"]}
    cats = {int(i): c for i, c, _, _ in st["observations"]}
    params = ReconstructionParams(**{"robot_radius_m": st["robot_radius_m"], **overrides})
    completer = _OracleCompleter(scene.gt_samples) if completer_name == "oracle" else make_completer(completer_name)
    rc = scene.raycasting_scene()
    n_obj = len(scene.gt_samples)
    gt = {int(i): np.asarray(p, dtype=np.float64) for i, p in scene.gt_samples.items()}

    def covered() -> float:
        total = 0.0
        for inst, samples in gt.items():
            scan = scans.get(inst)
            if scan is not None and len(scan):
                total += 100.0 / n_obj * float(np.mean(cKDTree(scan).query(samples, k=1)[0] <= TAU))
        return total

    start = covered()
    out: dict[str, Any] = {"tasks": 0, "gen_s": 0.0, "rounds": [], "rejected": {}, "candidates": 0, "searched": 0}
    for _ in range(rounds):
        obs = [ObjectObservation(i, cats[i], p, scan_normals[i]) for i, p in sorted(scans.items())
               if len(p) >= st["min_points"]]
        t0 = time.perf_counter()
        result = generate_reconstruction_tasks(obs, completer, planning, params, None, st["grid"])
        out["gen_s"] += time.perf_counter() - t0
        if not out["rounds"]:  # why the first round's searches rejected their candidates
            for a in result.objects:
                if a.view_search is None:
                    continue
                out["searched"] += 1
                out["candidates"] += a.view_search.candidates
                for k, v in a.view_search.rejected.items():
                    out["rejected"][k] = out["rejected"].get(k, 0) + v
        if not result.tasks:
            break
        for t in result.tasks:
            for vp in t.views:
                x, y, z, th, ph = vp
                d = math.hypot(x - t.base_x, y - t.base_y)
                if d > spec_body.arm_reach_m:
                    x = t.base_x + (x - t.base_x) * spec_body.arm_reach_m / d
                    y = t.base_y + (y - t.base_y) * spec_body.arm_reach_m / d
                z = min(max(z, spec_body.arm_min_height), spec_body.arm_max_height)
                pose = hand_camera_pose(x, y, z, th, float(np.clip(ph, -math.pi / 2, math.pi / 2)))
                r = render_depth(rc, scene.triangle_instance, HAND_CAMERA, pose)
                for inst in np.unique(r.instance[r.instance >= 0]):
                    pts = depth_to_points(np.where(r.instance == inst, r.depth_m, 0.0), HAND_CAMERA, pose)
                    both = np.vstack([scans.get(int(inst), np.zeros((0, 3))), pts])
                    nrm = np.vstack([scan_normals.get(int(inst), np.zeros((0, 3))), sample_normals(scene, pts)])
                    _, keep = np.unique(np.floor(both / 0.02).astype(np.int64), axis=0, return_index=True)
                    keep = np.sort(keep)
                    scans[int(inst)], scan_normals[int(inst)] = both[keep], nrm[keep]
                    cats.setdefault(int(inst), "unknown")
        out["tasks"] += len(result.tasks)
        out["rounds"].append((len(result.tasks), covered() - start))
    out["gained_points"] = covered() - start
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--method", default="ours")
    ap.add_argument("--config", default=None)
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--out", type=Path, default=Path("out/diag"))
    ap.add_argument("--heights", default="0.3:1.4,0.1:1.4,0.3:1.8",
                    help="camera height ranges to test reachability with, lo:hi,lo:hi")
    ap.add_argument("--arm-reach", type=float, default=1.0)
    ap.add_argument("--ranges", default="0.2:1.5", help="hand camera depth range lo:hi")
    ap.add_argument("--run-only", action="store_true")
    ap.add_argument("--probe", action="append", default=None, metavar="JSON",
                    help="replay task generation on the saved final state with these reconstruction overrides "
                         "(a JSON object; repeat for several variants; {} = the defaults) and print what its "
                         "tasks would add; --body sets the simulated arm limits for the renders")
    ap.add_argument("--body", default="{}", help="BodySpec overrides for --probe (JSON)")
    ap.add_argument("--rounds", type=int, default=1, help="--probe: generation rounds")
    ap.add_argument("--completer", choices=("learned", "geometric", "union", "oracle"), default="learned",
                    help="--probe's completer: union = learned and geometric clouds together; oracle = the ground "
                         "truth (what a perfect completer allows); with the thorough profile's coverage test add "
                         "\"max_completion_points\": 4096 for union, or it is subsampled to 2048")
    args = ap.parse_args()
    if args.probe:
        npz = run_mission(args.size, args.seed, args.method, args.config, args.robots, args.out)
        for text in args.probe:
            r = probe(npz.with_suffix(".state.pkl"), args.size, args.seed, json.loads(text), json.loads(args.body),
                      args.completer, args.rounds)
            rounds = " ".join(f"{n}:{g:+.2f}" for n, g in r["rounds"])
            print(f"probe {text}: {r['tasks']} tasks, +{r['gained_points']:.2f} O-Comp points "
                  f"(tasks:cumulative gain per round {rounds}), generation {r['gen_s']:.1f} s", flush=True)
            shares = ", ".join(f"{k} {100.0 * v / max(r['candidates'], 1):.0f} %" for k, v in r["rejected"].items() if v)
            print(f"  first round: {r['searched']} objects searched, {r['candidates']} candidate viewpoints; "
                  f"rejected: {shares}", flush=True)
        return
    npz = run_mission(args.size, args.seed, args.method, args.config, args.robots, args.out)
    if args.run_only:
        return
    heights = [tuple(float(v) for v in s.split(":")) for s in args.heights.split(",")]
    lo, hi = (float(v) for v in args.ranges.split(":"))
    diagnose(npz, args.size, args.seed, heights, args.arm_reach, (lo, hi))  # type: ignore[arg-type]


if __name__ == "__main__":
    main()
