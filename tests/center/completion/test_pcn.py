"""PCN-small: shapes, size budget, checkpoint round trip and clear errors; the committed checkpoint."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from center.completion.learned import (
    DEFAULT_CHECKPOINT,
    CheckpointError,
    LearnedCompleter,
    load_checkpoint,
    save_checkpoint,
)
from center.completion.pcn import PCNConfig, PCNSmall, denormalise, normalise


def test_network_shapes() -> None:
    cfg = PCNConfig()
    torch.manual_seed(0)
    model = PCNSmall(cfg)
    coarse, fine = model(torch.randn(3, cfg.input_points, 3))
    assert coarse.shape == (3, cfg.coarse_points, 3)
    assert fine.shape == (3, cfg.fine_points, 3) and cfg.fine_points == 2048
    # PointNet is count-agnostic: fewer input points still work (training uses subsets).
    assert model(torch.randn(2, 500, 3))[1].shape == (2, 2048, 3)
    n_params = sum(p.numel() for p in model.parameters())
    assert n_params * 2 < 3_000_000  # float16 checkpoint under ~3 MB


def test_config_validates() -> None:
    with pytest.raises(ValueError):
        PCNConfig(latent=0)
    with pytest.raises(ValueError):
        PCNConfig(grid_scale=-1.0)


def test_normalise_round_trip() -> None:
    p = np.random.default_rng(0).random((100, 3)) * [2.0, 1.0, 0.5] + [4.0, 5.0, 0.0]
    x, c, s = normalise(p)
    assert np.linalg.norm(x, axis=1).max() == pytest.approx(1.0, abs=1e-6)
    assert np.allclose(denormalise(x, c, s), p, atol=1e-5)


def test_checkpoint_round_trip(tmp_path: Path) -> None:
    torch.manual_seed(1)
    model = PCNSmall(PCNConfig(latent=32, coarse_points=16, coarse_hidden=32, fold_hidden=16))
    path = save_checkpoint(model, tmp_path / "m.pt", {"note": "tiny"})
    loaded, metrics = load_checkpoint(path)
    assert metrics == {"note": "tiny"} and loaded.config == model.config
    x = torch.randn(1, 64, 3)
    with torch.inference_mode():
        assert torch.allclose(model.eval()(x)[1], loaded(x)[1], atol=2e-2)  # float16 weights


def test_missing_and_corrupt_checkpoints_fail_clearly(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="not found"):
        LearnedCompleter(tmp_path / "nope.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"definitely not a checkpoint")
    with pytest.raises(CheckpointError, match="unreadable"):
        LearnedCompleter(bad)
    foreign = tmp_path / "foreign.pt"
    torch.save({"format": "something-else"}, foreign)
    with pytest.raises(CheckpointError, match="not a"):
        LearnedCompleter(foreign)


def test_committed_checkpoint_loads_small_and_fast() -> None:
    assert DEFAULT_CHECKPOINT.is_file(), "center/completion/weights/pcn_small.pt must be committed"
    assert DEFAULT_CHECKPOINT.stat().st_size < 3_500_000
    comp = LearnedCompleter()
    p = np.random.default_rng(0).random((3000, 3)) + [2.0, 3.0, 0.0]
    out = comp.complete(p)
    assert out.shape == (4096, 3) and np.isfinite(out).all()
    assert LearnedCompleter(include_input=False).complete(p).shape == (2048, 3)
    assert np.array_equal(out, comp.complete(p))  # seeded resampling: deterministic
    assert np.allclose(comp.complete_batch([p, p[:500]])[0], out, atol=1e-4)  # batch == single
