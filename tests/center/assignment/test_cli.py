from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from center.assignment.cli import add_solve_commands, run_solve_command
from center.assignment.instances import InstanceFormatError, read_barreto_dat, read_tsplib


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    add_solve_commands(parser.add_subparsers(dest="command"))
    return run_solve_command(parser.parse_args(argv))


def _euclid(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.hypot(*(a - b)))


def test_solve_tsp_output(benchdata, capsys) -> None:
    path = benchdata / "tsplib/eil51.tsp"
    assert _run(["solve", "tsp", str(path), "--time-limit", "0.2", "--seed", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    xy = read_tsplib(path).xy
    tour = out["tour"]
    assert sorted(tour) == list(range(51))
    cost = sum(int(np.floor(_euclid(xy[a], xy[b]) + 0.5)) for a, b in zip(tour, tour[1:] + tour[:1], strict=True))
    assert out["cost"] == cost and cost <= 426 * 1.02


def test_solve_mdmtsp_output(benchdata, capsys) -> None:
    path = benchdata / "mdmtsp/DAT/Barreto/Gaspelle21-5-f.dat"
    assert _run(["solve", "mdmtsp", str(path), "--time-limit", "0.3"]) == 0
    out = json.loads(capsys.readouterr().out)
    inst = read_barreto_dat(path)
    d = inst.n_depots
    xy = np.vstack([inst.depots, inst.customers])
    assert [t[0] for t in out["tours"]] == list(range(d))
    customers = sorted(c for t in out["tours"] for c in t[1:])
    assert customers == list(range(d, d + len(inst.customers)))
    cost = 0
    for t in out["tours"]:
        if len(t) > 1:
            cost += sum(int(np.floor(100 * _euclid(xy[a], xy[b]) + 0.5)) for a, b in zip(t, t[1:] + t[:1], strict=True))
    assert out["cost"] == cost


@pytest.mark.parametrize(
    "content",
    ["", "abc\n", "5\n2\n1 2\n3 4\n", "2\n1\n0 0\n1 x\n2 2\n"],
)
def test_broken_dat_files(tmp_path, capsys, content: str) -> None:
    f = tmp_path / "bad.dat"
    f.write_text(content)
    with pytest.raises(InstanceFormatError):
        read_barreto_dat(f)
    assert _run(["solve", "mdmtsp", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err


@pytest.mark.parametrize(
    "content",
    [
        "NAME: x\nTYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: GEO\nNODE_COORD_SECTION\n1 0 0\n2 1 1\n3 2 2\nEOF\n",
        "NAME: x\nTYPE: TSP\nDIMENSION: 4\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 1 1\n3 2 2\nEOF\n",
        "NAME: x\nTYPE: TSP\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 a 1\nEOF\n",
        "NAME: x\nTYPE: TSP\nEDGE_WEIGHT_TYPE: EUC_2D\n",
    ],
)
def test_broken_tsp_files(tmp_path, capsys, content: str) -> None:
    f = tmp_path / "bad.tsp"
    f.write_text(content)
    with pytest.raises(InstanceFormatError):
        read_tsplib(f)
    assert _run(["solve", "tsp", str(f)]) == 2
    assert capsys.readouterr().err.strip()


def test_missing_file_and_bad_limit(tmp_path, capsys) -> None:
    assert _run(["solve", "tsp", str(tmp_path / "none.tsp")]) == 2
    assert _run(["solve", "tsp", str(tmp_path / "none.tsp"), "--time-limit", "-1"]) == 2
    assert _run(["solve"]) == 2
