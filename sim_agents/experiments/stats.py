"""The issue's orderings, tested: paired one-sided t-tests over seeds, with the Wilcoxon signed-rank as a check.

Runs are paired by (size class, seed, robot count): the same scene and mission seed under two methods.
Each claim is tested per size class and pooled over the size classes. A claim "in every size class" holds
when it holds in each size class; any other claim is judged on the pooled pairs. A test *holds* when its
one-sided t-test gives p < ``ALPHA``; "not significant" means the means are ordered as claimed but p is not
below ``ALPHA`` (few seeds); "no" means the means are ordered the other way (or equal).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from .suite import METHOD_LABELS

ALPHA = 0.05


@dataclass(frozen=True)
class Claim:
    """``metric(a) <relation> factor * metric(b)``, or ``metric(a) <relation> threshold`` when ``b`` is None."""

    id: str
    text: str
    metric: str
    a: str
    b: str | None
    relation: str  # "less" | "greater"
    factor: float = 1.0
    threshold: float | None = None
    every_size: bool = False

    def __post_init__(self) -> None:
        if self.relation not in ("less", "greater"):
            raise ValueError("relation must be 'less' or 'greater'")
        if (self.b is None) == (self.threshold is None):
            raise ValueError("a claim compares with a method or a threshold, not both")


CLAIMS: tuple[Claim, ...] = (
    Claim("dong-tc", "Ours below Dong in T-C, in every size class", "t_c_min", "ours", "dong", "less",
          every_size=True),
    Claim("dong-tlb", "Ours below Dong in T-LB, in every size class", "t_lb", "ours", "dong", "less",
          every_size=True),
    Claim("dong-ocomp", "Ours above Dong in O-Comp, in every size class", "o_comp", "ours", "dong", "greater",
          every_size=True),
    Claim("nbo1-tc", "Ours below NBO×1 in T-C", "t_c_min", "ours", "nbo1", "less"),
    Claim("nbo1-dc", "Ours below NBO×1 in D-C", "d_c_m", "ours", "nbo1", "less"),
    Claim("nbo4-tc", "Ours below NBO×4 in T-C", "t_c_min", "ours", "nbo4", "less"),
    Claim("nbo4-dc", "Ours below NBO×4 in D-C", "d_c_m", "ours", "nbo4", "less"),
    Claim("noflow-tc", "NoFlow above Ours in T-C", "t_c_min", "noflow", "ours", "greater"),
    Claim("noex-tc", "NoEx above Ours in T-C", "t_c_min", "noex", "ours", "greater"),
    Claim("ours-tlb", "Ours' T-LB ≤ 0.05 (beyond the paper)", "t_lb", "ours", None, "less", threshold=0.05),
    Claim("dong-tc25", "Ours' T-C at least 25 % below Dong's, in every size class (beyond the paper)", "t_c_min",
          "ours", "dong", "less", factor=0.75, every_size=True),
)


@dataclass
class ClaimTest:
    """One claim on one scope (a size class or 'all')."""

    claim: str
    scope: str
    n: int
    mean_a: float = math.nan
    mean_b: float = math.nan
    """The comparison value: mean of factor * b, or the threshold."""
    mean_diff: float = math.nan
    t_p: float = math.nan
    wilcoxon_p: float = math.nan
    holds: str = "n/a"
    note: str = ""
    pairs: list[tuple[int, float, float]] = field(default_factory=list)
    """(seed, a, comparison value) per pair."""
    resolvable: float = math.nan
    """The smallest true mean difference the one-sided test would find at p < ``ALPHA`` four times in five at
    these pairs' spread (``paired_difference``): a 'not significant' ordering whose difference is below it was
    not measured either way, and more seeds may settle it."""


def paired_values(records: Iterable[dict[str, Any]], claim: Claim, sizes: Sequence[str],
                  robots: int) -> list[tuple[int, float, float]]:
    """(seed, metric of a, factor * metric of b or the threshold) for each paired run on ``sizes``."""
    by_key: dict[tuple[str, str, int], float] = {}
    for r in records:
        if r.get("status") != "ok" or r["robots"] != robots or r["size"] not in sizes:
            continue
        v = r["metrics"].get(claim.metric)
        if v is not None and math.isfinite(float(v)):
            by_key[(r["method"], r["size"], r["seed"])] = float(v)
    out = []
    for (method, size, seed), va in sorted(by_key.items(), key=lambda kv: (kv[0][1], kv[0][2])):
        if method != claim.a:
            continue
        if claim.b is None:
            out.append((seed, va, float(claim.threshold)))  # type: ignore[arg-type]
        elif (claim.b, size, seed) in by_key:
            out.append((seed, va, claim.factor * by_key[(claim.b, size, seed)]))
    return out


def one_sided_tests(a: np.ndarray, b: np.ndarray, relation: str) -> tuple[float, float, str]:
    """(t-test p, Wilcoxon p, note) for H1: a < b (``less``) or a > b (``greater``), paired."""
    d = a - b
    note = ""
    if len(d) < 2:
        return math.nan, math.nan, "one pair: no test"
    if np.allclose(d, d[0], rtol=0.0, atol=1e-12):  # no spread: the t statistic is undefined
        right = d[0] < 0 if relation == "less" else d[0] > 0
        t_p = 0.0 if right else 1.0
        note = "constant difference"
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            t_p = float(stats.ttest_rel(a, b, alternative=relation).pvalue)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            w_p = float(stats.wilcoxon(a, b, alternative=relation).pvalue)
    except ValueError:  # every difference zero
        w_p = math.nan
    return t_p, w_p, note


@dataclass(frozen=True)
class PairedDifference:
    """``b - a`` over paired runs (the same scene and seed under two variants): its mean with a two-sided
    confidence interval, the two-sided paired t-test's p, and the smallest true mean difference the test would
    find at ``ALPHA`` with the given power at this many pairs and this spread (``detectable``). Why the last:
    lockstep missions are chaotic (one frame more or less moves every later round), so seed-to-seed spread
    decides which effects a run of seeds can resolve; an effect below ``detectable`` that is "not significant"
    says nothing either way."""

    n: int
    mean_a: float
    mean_b: float
    diff: float
    ci_low: float
    ci_high: float
    p_two_sided: float
    detectable: float

    @property
    def relative(self) -> float:
        """``diff`` as a share of ``mean_a`` (nan when ``mean_a`` is 0)."""
        return self.diff / self.mean_a if self.mean_a else math.nan


def paired_difference(a: Sequence[float], b: Sequence[float], confidence: float = 0.95,
                      power: float = 0.8, one_sided: bool = False) -> PairedDifference:
    """Paired ``b - a`` (see :class:`PairedDifference`). ``detectable`` uses the usual approximation for a
    two-sided paired t-test, ``(t_{1-alpha/2, n-1} + t_{power, n-1}) * sd / sqrt(n)`` (``one_sided``: for the
    one-sided test of the orderings, ``t_{1-alpha, n-1}``); nan below two pairs."""
    av, bv = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if av.shape != bv.shape or av.ndim != 1:
        raise ValueError(f"paired_difference needs two equal-length 1-D sequences, got {av.shape} and {bv.shape}")
    if not (0.0 < confidence < 1.0 and 0.0 < power < 1.0):
        raise ValueError(f"confidence and power must lie in (0, 1), got {confidence} and {power}")
    n = len(av)
    if n == 0:
        return PairedDifference(0, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan)
    d = bv - av
    mean = float(d.mean())
    if n < 2:
        return PairedDifference(n, float(av.mean()), float(bv.mean()), mean, math.nan, math.nan, math.nan, math.nan)
    se = float(d.std(ddof=1)) / math.sqrt(n)
    half = float(stats.t.ppf(0.5 + confidence / 2.0, n - 1)) * se
    if se == 0.0:
        p = 1.0 if mean == 0.0 else 0.0
    else:
        p = float(2.0 * stats.t.sf(abs(mean) / se, n - 1))
    level = 1.0 - (ALPHA if one_sided else ALPHA / 2.0)
    detectable = (float(stats.t.ppf(level, n - 1)) + float(stats.t.ppf(power, n - 1))) * se
    return PairedDifference(n, float(av.mean()), float(bv.mean()), mean, mean - half, mean + half, p, detectable)


def _verdict(mean_diff: float, p: float, relation: str, n: int) -> str:
    if n == 0:
        return "n/a"
    ordered = mean_diff < 0 if relation == "less" else mean_diff > 0
    if not ordered:
        return "no"
    if n < 2 or not math.isfinite(p):
        return "not significant"
    return "yes" if p < ALPHA else "not significant"


def check_claim(records: Sequence[dict[str, Any]], claim: Claim, scope: str, sizes: Sequence[str], robots: int,
               available: Iterable[str]) -> ClaimTest:
    """One claim on the runs of ``sizes`` (named ``scope`` in the report)."""
    available = set(available)
    missing = [m for m in (claim.a, claim.b) if m is not None and m not in available]
    if missing:
        return ClaimTest(claim.id, scope, 0, note=", ".join(METHOD_LABELS.get(m, m) for m in missing)
                          + " not available in this build")
    pairs = paired_values(records, claim, sizes, robots)
    if not pairs:
        return ClaimTest(claim.id, scope, 0, note="no paired runs")
    a = np.array([p[1] for p in pairs])
    b = np.array([p[2] for p in pairs])
    t_p, w_p, note = one_sided_tests(a, b, claim.relation)
    diff = float(np.mean(a - b))
    resolvable = paired_difference(b, a, one_sided=True).detectable
    return ClaimTest(claim.id, scope, len(pairs), float(a.mean()), float(b.mean()), diff, t_p, w_p,
                      _verdict(diff, t_p, claim.relation, len(pairs)), note, pairs, resolvable)


@dataclass
class ClaimReport:
    claim: Claim
    verdict: str
    results: list[ClaimTest]


def evaluate(records: Sequence[dict[str, Any]], sizes: Sequence[str], robots: int, available: Iterable[str],
             claims: Sequence[Claim] = CLAIMS) -> list[ClaimReport]:
    """Every claim per size class and pooled, with its verdict (see the module docstring)."""
    available = tuple(available)
    reports = []
    for claim in claims:
        per_size = [check_claim(records, claim, s, (s,), robots, available) for s in sizes]
        pooled = check_claim(records, claim, "all", tuple(sizes), robots, available) if len(sizes) > 1 else None
        results = per_size + ([pooled] if pooled else [])
        if claim.every_size:
            verdicts = [r.holds for r in per_size]
            if "no" in verdicts:
                verdict = "no"
            elif all(v == "yes" for v in verdicts):
                verdict = "yes"
            elif "n/a" in verdicts:
                verdict = "n/a"
            else:
                verdict = "not significant"
        else:
            verdict = (pooled or per_size[0]).holds
        reports.append(ClaimReport(claim, verdict, results))
    return reports


def _num(v: float, digits: int = 3) -> str:
    if not math.isfinite(v):
        return "–"
    return f"{v:.{digits}g}" if abs(v) < 1e-3 and v != 0 else f"{v:.{digits}f}"


def _resolvable(r: ClaimTest) -> str:
    """``± d (x %)``: the difference these pairs resolve, and its share of B's mean."""
    if not math.isfinite(r.resolvable):
        return "–"
    share = f" ({100 * r.resolvable / abs(r.mean_b):.0f} %)" if math.isfinite(r.mean_b) and r.mean_b else ""
    return f"± {_num(r.resolvable)}{share}"


def _p(v: float) -> str:
    if not math.isfinite(v):
        return "–"
    return "< 0.001" if v < 1e-3 else f"{v:.3f}"


WHY: dict[str, str] = {
    "dong-tc": "our Dong runs exploration tasks only (as the issue defines it: frontier tasks, one sensor "
               "setup), so it never spends time on slow reconstruction scans; Ours' extra time is its "
               "reconstruction tasks (compare NoRe, the same exploration without them, and Ours' O-Comp gain). "
               "On small scenes the task flow's lead is short: Dong's robots wait for each other, but Ours' "
               "last exploration task ends little before Dong's mission does and the views of the objects found "
               "last come after it; Ours also makes more exploration views than Dong (a round comes whenever a "
               "robot runs dry and covers the frontier no queued view targets yet), and fewer views cost more "
               "reconstruction views later (BENCHMARKS.md, sessions 20 and 25)",
    "dong-tc25": "see 'Ours below Dong in T-C': the two do different amounts of work, and Ours' margin is what "
                 "Dong's robots lose waiting for each other less what Ours spends on reconstruction and extra "
                 "views. Dong's waiting grows with the fleet and Ours' extra work does not, so Ours' gain grows "
                 "with the fleet (fleet.md): with two robots Dong waits least and was the faster on the table of "
                 "record's medium seeds 0-2, and at four robots a quarter is about what the waiting leaves after "
                 "the reconstruction (the waiting and reconstruction shares by fleet size: BENCHMARKS.md, session "
                 "38). And the claim is tested: "
                 "to hold at p < 0.05 in a class, Ours' mean margin must pass 25 % by about 1.7 standard errors of "
                 "the paired difference (at 20 seeds 7-8 % of Dong's T-C; the rows' resolvable column gives the "
                 "scale), so a margin of 25 % on average does not pass (BENCHMARKS.md, session 37)",
    "dong-tlb": "Ours' idle time is mostly the tail of the mission, when the last robots finish tasks the "
                "idle ones could not reach sooner (the work queued behind them is shared out again: "
                "work_stealing, tail_rebalance)",
    "ours-tlb": "the remaining idle time is the mission's last tenth: the last robots finish the tasks they are on, "
                "which no idle robot would reach sooner (what is queued behind them is shared out again, "
                "tail_rebalance); fill views of the least complete objects and of those nearest a waiting robot "
                "(recon_fill_idle, recon_fill_nearest) keep robots scanning meanwhile (T-LB 0.043-0.052 -> 0.013 "
                "over the 55 runs of session 22's table, for T-C +0.5 to +2.3 %)",
    "dong-ocomp": "the head camera sees most of each object from the many exploration viewpoints, and the "
                  "paper's completeness test (mean max-normalised score < 0.2) passes most objects after "
                  "exploration, so few reconstruction tasks are made (configs/thorough-reconstruction.toml "
                  "makes more, at several times the T-C)",
    "nbo1-tc": "NBO×1's time is divided by the fleet size, as in the paper, so Ours is below it only if its "
               "fleet spends less robot time in all than the one robot alone: more than an n-fold speed-up "
               "from n robots. The paper's NBO×1 allowed it (its robot took 6.2× Ours' time on small scenes, "
               "87 robot-min against the fleet's 56: Liu's model-driven views and its back-and-forth between "
               "glimpsed objects); ours is Ours' own robot with Ours' reconstruction tasks, each taken nearest "
               "first, and it pays no coordination costs (mode switches between robots' queues, assignment "
               "detours); its one-view-at-a-time loop re-assesses an object after every view, so it judges "
               "objects complete after fewer views than Ours' batches of three (its O-Comp is lower)",
    "nbo1-dc": "NBO×1's distance is divided by the fleet size: one robot walks each corridor once, a fleet "
               "walks its shared corridors once per robot. (The paper's text divides both T-C and D-C, but its "
               "Table 2 gives NBO×1 a D-C within 15 % of NBO×4's in every class, as if its distance were not "
               "divided; the figures that follow give the one robot's undivided distance too, that reading's "
               "comparison)",
    "nbo4-tc": "an isolated robot only explores its own region and the longest region decides (a robot "
               "done with its region idles); the regions' sizes vary with the scene, and so does the gap",
    "nbo4-dc": "an isolated robot only travels within its own region and never crosses the others'",
    "noflow-tc": "NoFlow's robots wait for the slowest of each synchronous round, but planning in "
                 "batches on a fuller map they drive less (Ours' robots, never waiting, also take views of "
                 "frontiers another robot's scans would soon have opened): on a scene with little to reconstruct "
                 "the waiting is paid back in distance (BENCHMARKS.md, session 24)",
    "noex-tc": "NoEx's robots see only what the hand camera sees (1.5 m, narrow): obstacles above the "
               "lidar's plane stay off the map until a robot bumps into them, and frontiers its view range "
               "cannot reach are given up, so a NoEx mission can end with part of a scene unexplored",
}
"""The mechanism behind each claim when it fails in our runs (the report cites it; BENCHMARKS.md has the data)."""


def failing_scopes(rep: ClaimReport) -> list[str]:
    """The size classes a failing claim's figures should be read on: those with pairs where it does not hold,
    else (a pooled claim failing on classes that each hold) every class with pairs."""
    per_size = [r for r in rep.results if r.scope != "all" and r.n > 0]
    return [r.scope for r in per_size if r.holds != "yes"] or [r.scope for r in per_size]


def orderings_markdown(reports: Sequence[ClaimReport], robots: int,
                       evidence: Mapping[str, str] | None = None) -> str:
    """The report; ``evidence`` maps a claim's id to the figures of these runs behind its failure
    (``evidence.explain``), printed after the mechanism (``WHY``)."""
    evidence = evidence or {}
    lines = ["# Orderings (the issue's bar)", "",
             f"Runs with {robots} robots, paired by (size class, seed). Test: paired t-test over seeds "
             "(`scipy.stats.ttest_rel`, one-sided), the Wilcoxon signed-rank test (`scipy.stats.wilcoxon`, "
             "one-sided) as a check; a threshold claim uses the one-sample form against the threshold. "
             f"holds = yes when the t-test's p < {ALPHA}; 'not significant' = the means are ordered as claimed "
             "but p ≥ {ALPHA}; 'no' = the means are not ordered as claimed. A claim 'in every size class' holds "
             "when it holds in each; the others are judged on all size classes pooled. (With n pairs the "
             "Wilcoxon p cannot go below 1/2^n: it needs n ≥ 5 to reach 0.05.) resolvable = the smallest true "
             "difference the one-sided t-test finds at p < {ALPHA} four times in five at these pairs' spread "
             "(lockstep missions are chaotic: a 'not significant' difference below it is not measured either "
             "way, and more seeds may settle it).".replace("{ALPHA}", str(ALPHA)),
             "", "## Summary", "", "| Claim | holds | n (pooled) |", "|---|---|---|"]
    for rep in reports:
        n = rep.results[-1].n
        lines.append(f"| {rep.claim.text} | **{rep.verdict}** | {n} |")
    lines += ["", "## Per size class", "",
              "| Claim | scenes | test | n | mean A | mean B | mean A − B | resolvable | t-test p | Wilcoxon p | holds "
              "| note |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for rep in reports:
        c = rep.claim
        test = ("one-sample t, " if c.b is None else "paired t, ") + ("A < B" if c.relation == "less" else "A > B")
        a = METHOD_LABELS.get(c.a, c.a)
        b = (f"{c.threshold}" if c.b is None else
             (f"{c.factor:g}·{METHOD_LABELS.get(c.b, c.b)}" if c.factor != 1 else METHOD_LABELS.get(c.b, c.b)))
        for r in rep.results:
            lines.append(f"| {c.text} (A = {a}, B = {b}) | {r.scope} | {test} | {r.n} | {_num(r.mean_a)} | "
                         f"{_num(r.mean_b)} | {_num(r.mean_diff)} | {_resolvable(r)} | {_p(r.t_p)} | "
                         f"{_p(r.wilcoxon_p)} | {r.holds} | "
                         f"{r.note} |")
    failing = [rep for rep in reports if rep.verdict != "yes"]
    lines += ["", "## Where an ordering does not hold", ""]
    if not failing:
        lines.append("Every ordering holds.")
    for rep in failing:
        found = evidence.get(rep.claim.id)
        lines.append(f"- **{rep.claim.text}**: {rep.verdict}{_notes(rep)}"
                     + f". Why: {WHY.get(rep.claim.id, 'not analysed yet')}."
                     + (f" In these runs: {found}." if found else ""))
    return "\n".join(lines) + "\n"


def _notes(rep: ClaimReport) -> str:
    """The tests' notes in brackets; each with its scope unless every scope has the same (a size class with
    no paired runs must not read as the reason the pooled claim fails)."""
    notes = [r.note for r in rep.results]
    if not any(notes):
        return ""
    if all(n == notes[0] for n in notes):
        return f" ({notes[0]})"
    return " (" + "; ".join(f"{r.scope}: {r.note}" for r in rep.results if r.note) + ")"


def write_orderings(reports: Sequence[ClaimReport], out_dir: Path, robots: int,
                    evidence: Mapping[str, str] | None = None) -> list[Path]:
    """``orderings.md`` and ``orderings.json`` (every test with its pairs, and a failing claim's figures)."""
    out_dir = Path(out_dir)
    evidence = evidence or {}
    md = out_dir / "orderings.md"
    md.write_text(orderings_markdown(reports, robots, evidence), encoding="utf-8")
    js = out_dir / "orderings.json"
    data = [{"claim": asdict(rep.claim), "verdict": rep.verdict, "results": [_clean(asdict(r)) for r in rep.results]}
            | ({"evidence": evidence[rep.claim.id]} if evidence.get(rep.claim.id) else {})
            for rep in reports]
    js.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return [md, js]


def _clean(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}
