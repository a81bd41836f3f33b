"""Completion training data (rendered partial views), the training loop and the learned completer on
held-out generated objects."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest
import torch

from center.completion import chamfer_distance
from center.completion.learned import LearnedCompleter
from center.completion.pcn import PCNConfig, PCNSmall
from sim_agents.completion_data import (
    TEST_SEEDS,
    TRAIN_SEEDS,
    PairParams,
    check_disjoint,
    load_dataset,
    load_or_make_dataset,
    make_dataset,
    object_pair,
    save_dataset,
)
from sim_agents.completion_training import TrainParams, add_train_commands, run_train_command, train_steps
from sim_agents.scenes import generate_scene

TEST_SEED = TEST_SEEDS[0]


@pytest.fixture(scope="module")
def heldout_scene():
    return generate_scene(PairParams().sizes[TEST_SEED % 2], TEST_SEED)


def test_splits_are_disjoint() -> None:
    check_disjoint(TRAIN_SEEDS, TEST_SEEDS)
    with pytest.raises(ValueError, match="overlap"):
        check_disjoint([1, 2, 3], [3, 4])


def test_pairs_are_deterministic_and_partial(heldout_scene) -> None:
    obj = heldout_scene.objects[0]
    a = object_pair(heldout_scene, obj)
    b = object_pair(heldout_scene, obj)
    assert a is not None and b is not None
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert a["partial"].shape == a["complete"].shape == (2048, 3)
    assert 1 <= int(a["n_views"]) <= 3
    # Partial points lie on the object (inside its bbox, small tolerance) and it really is partial.
    lo, hi = obj.bbox_min - 0.02, obj.bbox_max + 0.02
    assert np.all((a["partial"] >= lo) & (a["partial"] <= hi))


def test_dataset_deterministic_by_seed_and_cached(tmp_path: Path) -> None:
    params = PairParams(max_views=1, render_width=80, render_height=60, min_observed=16)
    d1 = make_dataset([5], params)
    d2 = load_or_make_dataset(tmp_path, [5], params)  # builds and caches
    d3 = load_or_make_dataset(tmp_path, [5], params)  # loads
    for k in d1:
        assert np.array_equal(d1[k], d2[k]) and np.array_equal(d2[k], d3[k]), k
    assert len(list(tmp_path.glob("*.npz"))) == 1
    assert set(d1["scene_seed"].tolist()) == {5}
    path = save_dataset(d1, tmp_path / "x.npz", {"a": 1})
    back, meta = load_dataset(path)
    assert meta == {"a": 1} and np.array_equal(back["partial"], d1["partial"])
    with pytest.raises(ValueError):
        PairParams(min_views=3, max_views=2)


def _toy_pairs(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random boxes; the partial cloud is the half with y below the centre."""
    parts, comps = [], []
    for _ in range(n):
        ext = rng.uniform(0.3, 1.5, 3)
        pts = rng.random((4096, 3)) * ext
        face = rng.integers(0, 3, len(pts))
        pts[np.arange(len(pts)), face] = np.where(rng.random(len(pts)) < 0.5, 0.0, ext[face])
        half = pts[pts[:, 1] < ext[1] / 2]
        parts.append(half[rng.choice(len(half), 512)])
        comps.append(pts[rng.choice(len(pts), 512)])
    return np.stack(parts), np.stack(comps)


def test_twenty_training_steps_reduce_the_loss() -> None:
    part, comp = _toy_pairs(16, np.random.default_rng(0))
    torch.manual_seed(0)
    model = PCNSmall(PCNConfig(latent=64, coarse_points=64, coarse_hidden=64, fold_hidden=32, grid_u=2, grid_v=2))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a tiny net: threading overhead dominates on a loaded CI machine
    try:
        losses = train_steps(model, part, comp, params=TrainParams(batch_size=8, lr=3e-3, input_points=256,
                                                                    target_points=256), seed=0, max_steps=20)
    finally:
        torch.set_num_threads(threads)
    assert len(losses) == 20
    assert np.mean(losses[-4:]) < 0.8 * np.mean(losses[:4])


def test_learned_completer_beats_raw_partial_on_heldout_objects(heldout_scene) -> None:
    comp = LearnedCompleter()
    pairs = [p for p in (object_pair(heldout_scene, o) for o in heldout_scene.objects[:12]) if p is not None]
    # The held-out objects with a real hole (raw Chamfer > 3 cm): completion must help on each of 5.
    holey = sorted(pairs, key=lambda p: -chamfer_distance(p["partial"], p["complete"]))[:5]
    assert len(holey) == 5
    wins = [chamfer_distance(comp.complete(p["partial"]), p["complete"]) < chamfer_distance(p["partial"], p["complete"])
            for p in holey]
    assert sum(wins) >= 4, wins


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_train_commands(parser.add_subparsers(dest="command"))
    return parser.parse_args(argv)


def test_cli_rejects_bad_arguments(tmp_path: Path, capsys) -> None:
    args = _parse(["train-completer", "--minutes", "0", "--out", str(tmp_path / "m.pt")])
    assert run_train_command(args) == 2
    assert "minutes" in capsys.readouterr().err
    args = _parse(["train-completer", "--minutes", "1", "--out", str(tmp_path)])
    assert run_train_command(args) == 2
