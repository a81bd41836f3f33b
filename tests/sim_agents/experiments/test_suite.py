"""The suites' run matrices, start poses for big fleets, the run records and their resume bookkeeping."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim_agents.experiments import suite as S
from sim_agents.scenes import two_room_scene


def test_paper_suite_lists_every_method_and_the_fleet() -> None:
    paper = S.SUITES["paper"]
    runs = paper.runs()
    assert {r.method for r in runs} == set(S.ALL_METHODS)
    main = 10 * 3 * 5  # methods x sizes x seeds at 4 robots
    fleet_extra = 3 * 3 * 3  # ours/noflow/dong x seeds 0-2 x {2, 8, 16} robots (4 robots are main runs)
    assert len(runs) == len({r.key for r in runs}) == main + fleet_extra
    assert runs[0].size == "large" and runs[0].robots == 4  # the slowest first
    assert paper.start_poses_needed() == {"small": 4, "medium": 16, "large": 4}


def test_narrowing_a_suite() -> None:
    s = S.SUITES["paper"].narrowed(methods=["ours", "dong"], sizes=["small"], seeds=[3], fleet_robots=[2])
    assert s.fleet_methods == ("ours", "dong") and s.fleet_size == "small" and s.fleet_seeds == (3,)
    assert {r.key for r in s.runs()} == {"ours_small_s3_r4", "dong_small_s3_r4", "ours_small_s3_r2",
                                         "dong_small_s3_r2"}
    assert not S.SUITES["paper"].narrowed(fleet_robots=()).has_fleet
    with pytest.raises(ValueError, match="unknown method"):
        S.Suite("x", "", methods=("magic",))
    assert S.SUITES["quick"].config_tag() != S.SUITES["smoke"].config_tag()


def test_the_record_suite_runs_the_slow_methods_on_fewer_seeds() -> None:
    """The table of record: Ours and Dong on 20 seeds of each class, the ablations on the seeds sessions ran
    them on; ``--seeds`` narrows both."""
    record = S.SUITES["record"]
    runs = record.runs()
    count: dict[tuple[str, str], int] = {}
    for r in runs:
        if r.robots == 4:
            count[(r.method, r.size)] = count.get((r.method, r.size), 0) + 1
    assert all(count[(m, s)] == 20 for m in ("ours", "dong") for s in S.SIZES)
    assert count[("noflow", "small")] == 10 and count[("noflow", "medium")] == 5 and count[("noflow", "large")] == 5
    assert count[("noex", "medium")] == 3 and count[("noex", "large")] == 3
    # every ablation on seeds 0-2 of every class: Table 3's pooled rows compare them on the same nine scenes
    assert all(count[(m, s)] == 3 for m in ("nore", "nosw-1e3r", "nosw-2e2r", "nosw-3e1r") for s in S.SIZES)
    assert all(count[("nbo4", s)] == 10 and count[("nbo1", s)] == 5 for s in S.SIZES)
    assert sum(count.values()) == 232
    assert len(runs) == 232 + 3 * 3 * 3  # fleet: ours/noflow/dong on medium seeds 0-2 at 2, 8 and 16 robots
    assert record.runs_seed("noex", "small", 4) and not record.runs_seed("noex", "small", 5)
    assert record.runs_seed("ours", "large", 19)
    narrow = record.narrowed(seeds=[3, 4, 12], fleet_robots=())
    assert {r.key for r in narrow.runs() if r.method == "noflow"} == {
        f"noflow_{size}_s{seed}_r4" for size in S.SIZES for seed in (3, 4)}
    assert record.config_tag() == S.SUITES["paper"].config_tag()  # what runs is the same; the matrix differs
    with pytest.raises(ValueError, match="unknown size class"):
        S.Suite("x", "", method_seeds={"ours": {"huge": (0,)}})


def test_the_quick_suite_runs_noex_on_two_seeds_and_the_fleet_on_two_counts() -> None:
    """The quick suite must stay under the issue's 10 minutes on 2 cores (10.5 min in session 38 with NoEx on
    three seeds and an 8-robot fleet point): NoEx, 3x Ours' CPU time a run, keeps the two pairs its ordering needs."""
    quick = S.SUITES["quick"]
    keys = {r.key for r in quick.runs()}
    assert {k for k in keys if k.startswith("noex")} == {"noex_small_s1_r4", "noex_small_s2_r4"}
    assert {k for k in keys if k.startswith("ours")} == {"ours_small_s0_r2", *(f"ours_small_s{s}_r4" for s in range(3))}
    assert len(keys) == 5 * 3 + 2 + 3  # five methods on 3 seeds, NoEx on 2, ours/noflow/dong at 2 robots


def test_a_folder_suite_keeps_the_method_seeds_and_widens_them(tmp_path) -> None:
    made = S.SUITES["record"].narrowed(methods=["ours", "noex"], sizes=["small"], seeds=[0, 1, 7], fleet_robots=())
    assert {r.key for r in made.runs()} == {"ours_small_s0_r4", "ours_small_s1_r4", "ours_small_s7_r4",
                                            "noex_small_s0_r4", "noex_small_s1_r4"}
    S.write_suite_file(tmp_path, made)
    tag = made.config_tag()
    # noex seed 7 is outside the record's seeds for it, but the folder holds it (run with --seeds by hand)
    lines = [_record("noex", "small", 7, 4, tag), _record("ours", "small", 0, 4, tag)]
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines), encoding="utf-8")
    got = S.folder_suite(tmp_path)
    assert got is not None and got.method_seeds["noex"]["small"] == (0, 1, 7)
    assert "noex_small_s7_r4" in {r.key for r in got.runs()}


def test_extra_start_poses_keep_the_first_ones() -> None:
    scene = two_room_scene(samples_per_object=50)
    poses = S.extend_start_poses(scene, 14, seed=0)
    assert poses.shape == (14, 3)
    np.testing.assert_array_equal(poses[:8], scene.start_poses)
    grid = scene.ground_truth()
    assert grid.is_collision_free(poses[:, :2]).all() and grid.is_reachable(poses[:, :2]).all()
    gaps = np.linalg.norm(poses[:, None, :2] - poses[None, :, :2], axis=2) + 99 * np.eye(14)
    assert gaps.min() >= 2 * grid.robot_radius + 0.1 - 1e-9
    with pytest.raises(ValueError, match="cannot fit"):
        S.extend_start_poses(scene, 500, seed=0)


def test_a_failing_run_is_a_record(tmp_path) -> None:
    rec = S.execute_run(S.RunSpec("ours", S.FIXTURE, 0, 9), {}, 60.0, str(tmp_path), 0, "cfg")
    assert rec["status"] == "failed" and "start poses" in rec["error"] and rec["config"] == "cfg"
    json.dumps(rec)  # a runs.jsonl line


def test_latest_record_wins_and_torn_lines_are_skipped(tmp_path) -> None:
    lines = [{"key": "a", "status": "failed", "config": "c1"}, {"key": "a", "status": "ok", "config": "c1"},
             {"key": "b", "status": "ok", "config": "c2"}]
    (tmp_path / "runs.jsonl").write_text("\n".join(json.dumps(x) for x in lines) + '\n{"key": "c", "sta')
    assert [r["status"] for r in S.load_records(tmp_path, "c1")] == ["ok"]
    assert {r["key"] for r in S.load_records(tmp_path)} == {"a", "b"}
    assert S.load_detail(tmp_path, {"detail": "missing.json.gz"}) is None


def _record(method: str, size: str, seed: int, robots: int, config: str) -> dict[str, object]:
    return {"key": S.RunSpec(method, size, seed, robots).key, "method": method, "size": size, "seed": seed,
            "robots": robots, "config": config, "status": "ok", "metrics": {"t_c_min": 2.0}}


def test_a_folder_suite_is_its_suite_file_widened_to_the_runs_it_holds(tmp_path) -> None:
    """A folder resumed with more seeds (or merged from two) is reported with all its runs, not only the last
    suite's; runs of other settings do not count, and those at other robot counts widen the fleet sweep (on
    its size class), not the main matrix."""
    assert S.folder_suite(tmp_path) is None
    made = S.SUITES["paper"].narrowed(methods=["ours", "dong"], sizes=["medium"], seeds=[0, 1])
    S.write_suite_file(tmp_path, made)
    tag = made.config_tag()
    lines = [_record("ours", "medium", 0, 4, tag), _record("noflow", "small", 25, 4, tag),
             _record("ours", "large", 30, 4, "other-tag"), _record("ours", "medium", 40, 8, tag),
             _record("noflow", "large", 41, 8, tag)]
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines), encoding="utf-8")
    got = S.folder_suite(tmp_path)
    assert got is not None and got.config_tag() == tag and got.name == "paper"
    assert got.methods == ("ours", "dong", "noflow")  # table order
    assert got.sizes == ("small", "medium") and got.seeds == (0, 1, 25)
    assert made.fleet_size == "medium" and made.fleet_seeds == (0, 1) and made.fleet_methods == ("ours", "dong")
    assert got.fleet_robots == (2, 4, 8, 16) and got.fleet_seeds == (0, 1, 40)
    assert got.fleet_methods == ("ours", "dong")  # NoFlow's 8-robot run is on a large scene, not the sweep's
    bare = S.SUITES["paper"].narrowed(methods=["ours"], sizes=["medium"], seeds=[0], fleet_robots=())
    S.write_suite_file(tmp_path, bare)  # a --no-fleet suite: the fleet runs merged in still show
    got = S.folder_suite(tmp_path)
    assert got is not None and got.fleet_robots == (8,) and got.fleet_seeds == (0, 40) and got.has_fleet


@pytest.mark.parametrize("text, match", [
    ("[1, 2]", "not a JSON object"),
    ('{"name": "x", "description": "", "methods": ["magic"]}', "unknown method"),
    ('{"name": "x", "description": "", "colour": "red"}', "colour"),
    ("{not json", "not a suite file"),
])
def test_a_broken_suite_file_is_an_error_that_names_it(tmp_path, text: str, match: str) -> None:
    (tmp_path / S.SUITE_FILE).write_text(text, encoding="utf-8")
    with pytest.raises(ValueError, match=match) as info:
        S.folder_suite(tmp_path)
    assert S.SUITE_FILE in str(info.value)


def test_a_suite_file_whose_overrides_were_edited_is_refused(tmp_path) -> None:
    path = S.write_suite_file(tmp_path, S.SUITES["smoke"])  # a suite with overrides of its own
    data = json.loads(path.read_text(encoding="utf-8"))
    data["overrides"] = {}
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(ValueError, match="does not match its overrides"):
        S.folder_suite(tmp_path)
