"""Reproducible across machines: how far results move between BLAS kernels, and the checks built on it.

Same seed, same machine, same BLAS: the study table is identical, byte for byte (``tests/test_determinism``).
Another CPU runs other floating-point kernels (OpenBLAS picks one per CPU: Haswell, Zen, Sandybridge,
an ARM core, ...): sums are taken in another order, round-off changes in the last digit, and the closed
loop carries it on (a trial's ``v_avg`` moves near its 8th digit). So across machines the promise is
(1) every trial measure within a *measured* tolerance of the shipped table and (2) every ANOVA,
sphericity and Bonferroni decision the same.

The measurement: ``python -m hrc.study.reproducibility measure --out hrc/assets/cross_machine.json`` runs the
same study trials (the first participants of the default study, in the Williams and the fixed order)
in subprocesses under the default kernel and under other OpenBLAS kernels this CPU can run
(``OPENBLAS_CORETYPE``), fits the response model (``hrc.study.calibration.calibrate``) on the shipped table
under each, and writes per measure the largest absolute and relative difference from the default
kernel, the worst trial, and whether every decision is equal. The tests and chapter 10 take their
tolerances from that asset times :data:`SAFETY`, never from a number typed in a test.

The provenance of the shipped tables (``hrc/assets/response_model_provenance.json``, written by
``hrc calibrate`` beside the model): the command and its arguments, the parameter and code
fingerprints, the sha256 of each file written, and the machine and BLAS that wrote them.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from .. import _checks
from ..stats import ASSETS

SPREAD_PATH = ASSETS / "cross_machine.json"
"""The measured spread between BLAS kernels (written by :data:`MEASURE_COMMAND`)."""
MEASURE_COMMAND = ("python -m hrc.study.reproducibility measure --participants 4 --fixed-participants 2 "
                   "--out hrc/assets/cross_machine.json")
"""The command that wrote the shipped :data:`SPREAD_PATH` (7 min on two idle cores here: four kernels of 24 trials)."""
SAFETY = 10.0
"""Tolerance = SAFETY x the largest difference measured between kernels (chosen: the measurement covers
a few kernels of one CPU and the first participants only; other CPUs and trials may move somewhat more,
an order of magnitude covers that, and still lies orders below what a change of the code or of a
parameter does to a trial, see :func:`tolerances`)."""
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Thread counts the Makefile sets to 1 (the trials are small; one BLAS thread per worker process)."""
ENV_VARS = ("OPENBLAS_CORETYPE", *THREAD_VARS, "PYTHONHASHSEED")
"""The environment variables recorded with a measurement and a provenance."""
KERNELS = {"x86_64": ("default", "Sandybridge", "Nehalem", "Prescott"), "aarch64": ("default", "ARMV8")}
"""OpenBLAS kernels ``measure`` compares by default, per machine (``default``: the one OpenBLAS picks)."""
KEYS = ("participant", "condition", "order", "sequence", "trial_seed", "wheel_style", "finished")
"""Columns that say which trial a row is: equal, always."""
TIMING = ("wall_time_s", "mpc_solve_ms_median")
"""Wall-clock columns: they measure the machine, not the model; never compared."""
COEFFICIENTS = ("gamma", "sigma_u", "sigma_v", "beta", "tau")
"""The response model's coefficients compared between kernels (per instrument)."""


# --------------------------------------------------------------------------- what this machine is
def blas_info() -> list[dict]:
    """The BLAS libraries loaded in this process (threadpoolctl): library, version, kernel, threads."""
    import scipy.linalg  # noqa: F401  (loads scipy's own OpenBLAS too)

    try:
        from threadpoolctl import threadpool_info
    except ImportError:                  # not a dependency of hrc itself (scikit-learn brings it)
        return []
    return [{k: d.get(k) for k in ("internal_api", "prefix", "version", "architecture", "num_threads")}
            for d in threadpool_info() if d.get("user_api") == "blas"]


def machine_info() -> dict:
    """CPU, OS and library versions of this machine."""
    import scipy

    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith(("model name", "cpu model")):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"machine": platform.machine(), "cpu": cpu, "system": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
            "pandas": pd.__version__, "env": {k: os.environ.get(k) for k in ENV_VARS}}


def code_sha256() -> str:
    """sha256 of every ``hrc/**/*.py`` (path and bytes, sorted): which code produced a result."""
    root = Path(__file__).resolve().parents[1]   # hrc/
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def params_sha256() -> str:
    """sha256 of the default parameters (``hrc.study.resume.params_hash(DEFAULT)``)."""
    from ..params import DEFAULT
    from .resume import params_hash

    return params_hash(DEFAULT)


def file_sha256(path) -> str:
    if not isinstance(path, (str, os.PathLike)) or not Path(path).is_file():
        raise ValueError(f"path = {_checks.short(path)} is invalid: must be an existing file")
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --------------------------------------------------------------------------- provenance of the shipped tables
PROVENANCE_PATH = ASSETS / "response_model_provenance.json"


def provenance_path(model_path) -> Path:
    """Where ``hrc calibrate`` writes the provenance of a model (and the tables written with it)."""
    if not isinstance(model_path, (str, os.PathLike)):
        raise ValueError(f"model_path = {_checks.short(model_path)} is invalid: must be a file path")
    p = Path(model_path)
    return p.with_name(f"{p.stem}_provenance.json")


def provenance(command: str, arguments: dict, files: dict) -> dict:
    """What produced ``files`` ({role: path}): command, arguments, fingerprints, machine and BLAS."""
    if not isinstance(command, str):
        raise ValueError(f"command = {_checks.short(command)} is invalid: must be the command line, a str")
    for name, d in (("arguments", arguments), ("files", files)):
        if not isinstance(d, dict):
            raise ValueError(f"{name} = {_checks.short(d)} is invalid: must be a dict")
    return {"what": "provenance of the response model and the study tables written with it (hrc calibrate)",
            "command": command, "arguments": arguments,
            "files": {role: {"name": Path(p).name, "sha256": file_sha256(p)} for role, p in files.items()},
            "params_sha256": params_sha256(), "code_sha256": code_sha256(),
            "machine": machine_info(), "blas": blas_info(),
            "promise": "byte-identical on the same machine and BLAS; across machines within the tolerance "
                       "of hrc/assets/cross_machine.json (x SAFETY) and the same decisions"}


def write_provenance(model_path, arguments: dict, files: dict) -> Path:
    """Write :func:`provenance` beside ``model_path`` (atomically); returns its path."""
    from .response import REFIT_COMMAND

    out = provenance_path(model_path)
    if not out.parent.is_dir():
        raise ValueError(f"model_path = {str(model_path)!r} is invalid: its folder does not exist")
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(json.dumps(provenance(REFIT_COMMAND, arguments, files), indent=1) + "\n")
    os.replace(tmp, out)
    return out


def load_provenance(path=None) -> dict:
    path = PROVENANCE_PATH if path is None else Path(path)
    if not path.is_file():
        raise ValueError(f"no provenance at {path}: the shipped tables are written (with it) by "
                         "`python -m hrc calibrate --save-study ... --save-fixed ...`")
    return json.loads(path.read_text())


def provenance_line(prov: dict | None = None) -> str:
    """One line: which machine and kernel wrote the shipped tables, and which this is."""
    if prov is not None and not isinstance(prov, dict):
        raise ValueError(f"prov = {_checks.short(prov)} is invalid: must be a provenance dict (load_provenance) or None")
    try:
        prov = load_provenance() if prov is None else prov
        there = f"{prov['machine'].get('cpu')} ({', '.join(str(b.get('architecture')) for b in prov['blas'])})"
    except (ValueError, KeyError, TypeError):
        there = "unknown (no provenance)"
    here = f"{machine_info()['cpu']} ({', '.join(str(b.get('architecture')) for b in blas_info())})"
    return f"shipped tables written on {there}; this run on {here}"


# --------------------------------------------------------------------------- the measured spread and tolerances
def load_spread(path=None) -> dict:
    """The shipped measurement (:data:`SPREAD_PATH`), checked to hold what the tolerances need."""
    path = SPREAD_PATH if path is None else Path(path)
    if not path.is_file():
        raise ValueError(f"no measured spread at {path}: write it with `{MEASURE_COMMAND}`")
    data = json.loads(path.read_text())
    if not (isinstance(data, dict) and isinstance(data.get("measures"), dict)
            and isinstance(data.get("calibration"), dict)):
        raise ValueError(f"{path} is invalid: must hold 'measures' and 'calibration' (written by `{MEASURE_COMMAND}`)")
    return data


def tolerances(spread: dict | None = None, safety: float = SAFETY) -> dict:
    """Allowed absolute difference per trial measure: ``safety`` x the largest measured between kernels.

    A measure that did not move between kernels in the measurement (counts, tick-quantised times that
    never flipped a tick) must be equal. A measure the measurement did not see (a column added since)
    must be equal too, until the measurement is re-run.
    """
    spread = load_spread() if spread is None else _spread_arg(spread, "measures")
    return {m: safety * float(s["max_abs"]) for m, s in spread["measures"].items()}


def _spread_arg(spread, part: str) -> dict:
    if not (isinstance(spread, dict) and isinstance(spread.get(part), dict)):
        raise ValueError(f"spread = {_checks.short(spread)} is invalid: must be a measured spread (load_spread) "
                         f"with its {part!r}")
    return spread


def model_tolerances(spread: dict | None = None, safety: float = SAFETY) -> dict:
    """Allowed absolute difference of every coefficient of each instrument's response model in a refit
    of the same table: ``safety`` x the largest move measured (between kernels, and with the table's
    measures perturbed by the trial spread), as a share of the instrument's answer step, x its step.

    One share for all instruments and coefficients, because a refit moves in two ways: by round-off,
    and by a jump when round-off flips one rounded answer of its refinement draws (``calibrate``
    scores answers on the instrument's grid). A jump can hit any coefficient of any instrument, and
    which one it hits on another machine is luck, so the largest seen anywhere bounds them all.
    """
    from .questionnaires import QUESTIONNAIRES

    spread = load_spread() if spread is None else _spread_arg(spread, "calibration")
    share = float(spread["calibration"]["max_share_of_step"])
    return {ins: safety * share * q.step for ins, q in QUESTIONNAIRES.items()}


# --------------------------------------------------------------------------- comparisons
def measure_columns(df: pd.DataFrame) -> list[str]:
    """The numeric columns of a study table that are measures (not keys, not wall-clock)."""
    _checks.table(df, "df")
    return [c for c in df.columns if c not in KEYS and c not in TIMING and pd.api.types.is_numeric_dtype(df[c])
            and not pd.api.types.is_bool_dtype(df[c])]


def _aligned(fresh: pd.DataFrame, shipped: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    for name, d in (("fresh", fresh), ("shipped", shipped)):
        if not isinstance(d, pd.DataFrame) or not {"participant", "condition"} <= set(d.columns):
            raise ValueError(f"{name} must be a study table (a DataFrame with participant and condition)")
    a = fresh.sort_values(["participant", "condition"]).reset_index(drop=True)
    b = shipped.sort_values(["participant", "condition"]).reset_index(drop=True)
    ka, kb = list(zip(a.participant, a.condition)), list(zip(b.participant, b.condition))
    if ka != kb:
        raise AssertionError(f"the fresh trials {ka[:4]}... are not the shipped rows' {kb[:4]}...")
    return a, b


def differences(fresh: pd.DataFrame, shipped: pd.DataFrame) -> pd.DataFrame:
    """Per measure of both tables: largest absolute and relative difference, its trial and both values."""
    a, b = _aligned(fresh, shipped)
    rows = []
    for m in [c for c in measure_columns(b) if c in a.columns]:
        x, y = a[m].to_numpy(float), b[m].to_numpy(float)
        d = np.where(np.isnan(x) & np.isnan(y), 0.0, np.abs(x - y))
        d = np.where(np.isnan(d), np.inf, d)                    # a NaN against a number: a difference
        i = int(np.argmax(d))
        rel = d / np.maximum(np.maximum(np.abs(x), np.abs(y)), np.finfo(float).tiny)
        rows.append({"measure": m, "max_abs": float(d[i]), "max_rel": float(rel.max()),
                     "trials_differing": int((d > 0).sum()), "trials": len(d),
                     "participant": int(a.participant[i]), "condition": a.condition[i],
                     "fresh": float(x[i]), "shipped": float(y[i])})
    return pd.DataFrame(rows).set_index("measure")


def decisions(study_df: pd.DataFrame, paper: dict | None = None) -> pd.Series:
    """Every decision of ``stats.reproduction_table`` (omnibus, sphericity, Bonferroni pairs, the
    velocity bands): ``"measure: quantity" -> the package's True/False``."""
    import warnings

    from .. import stats

    with warnings.catch_warnings():      # two participants: scipy/pingouin warn of degenerate moments
        warnings.simplefilter("ignore", RuntimeWarning)
        t = stats.reproduction_table(study_df, paper)
    t = t[t["test"].astype(bool)]
    return pd.Series([bool(v) for v in t["package"]], index=[f"{m}: {q}" for m, q in zip(t.measure, t.quantity)])


def different_decisions(a: pd.DataFrame, b: pd.DataFrame, paper: dict | None = None) -> list[str]:
    """The decisions that differ between two study tables of the same trials ([] when all agree)."""
    _checks.table(a, "a", ("participant", "condition"))
    _checks.table(b, "b", ("participant", "condition"))
    da, db = decisions(a, paper), decisions(b, paper)
    return sorted(set(da.index) ^ set(db.index)) + [k for k in da.index if k in db.index and da[k] != db[k]]


class Comparison:
    """A fresh run of some trials against the shipped rows: differences, tolerances, decisions.

    Both tables are first scored by the shipped response model (seed 0): the questionnaire answers of a
    two-participant study are other draws than those of the same participants in the twenty-participant
    table, so only answers drawn alike can be compared (they then differ only where the trials do).

    ``check()`` raises AssertionError naming every measure beyond its tolerance, the trial and both
    values, and every decision that differs; ``in_words()`` says how big the difference is.
    """

    def __init__(self, fresh: pd.DataFrame, shipped: pd.DataFrame, spread: dict | None = None,
                 safety: float = SAFETY, with_decisions: bool = True):
        from . import response

        a, b = _aligned(fresh, shipped)
        model = response.load_model()        # both scored alike: a study of 2 draws other answers than one of 20
        a, b = response.rescore(a, model, 0), response.rescore(b, model, 0)
        bad_keys = [k for k in KEYS if k in a.columns and k in b.columns and not (a[k] == b[k]).all()]
        self.keys_differ = bad_keys
        self.diff = differences(a, b)
        tol = tolerances(spread, safety)
        self.diff["tolerance"] = [tol.get(m, 0.0) for m in self.diff.index]
        self.diff["within"] = self.diff["max_abs"] <= self.diff["tolerance"]
        self.decisions_differ = different_decisions(a, b) if with_decisions else []
        self.n_trials, self.safety = len(a), safety

    @property
    def ok(self) -> bool:
        return not self.keys_differ and bool(self.diff["within"].all()) and not self.decisions_differ

    def check(self) -> Comparison:
        if self.ok:
            return self
        lines = [f"{m}: {r.fresh!r} here vs {r.shipped!r} shipped (participant {r.participant}, {r.condition}), "
                 f"|difference| {r.max_abs:.3g} > tolerance {r.tolerance:.3g}"
                 for m, r in self.diff[~self.diff["within"]].iterrows()]
        lines += [f"trial keys differ: {', '.join(self.keys_differ)}"] if self.keys_differ else []
        lines += [f"decision differs: {d}" for d in self.decisions_differ]
        raise AssertionError(
            "the fresh trials are not the shipped rows within the cross-machine tolerance "
            f"({self.safety:g} x the spread measured between BLAS kernels, {SPREAD_PATH.name}):\n  "
            + "\n  ".join(lines) + f"\n{provenance_line()}\nIf the code or parameters changed, regenerate the "
            "shipped tables with `python -m hrc calibrate --save-study assets/study_default.csv "
            f"--save-fixed assets/study_fixed_order.csv`, then the spread with `{MEASURE_COMMAND}`.")

    def in_words(self) -> str:
        """The size of the difference in plain words (for the book)."""
        d, n = self.diff, self.n_trials
        moved = d[d["max_abs"] > 0]
        dec = ("every ANOVA, sphericity and Bonferroni decision is the same"
               if not self.decisions_differ else f"{len(self.decisions_differ)} decision(s) differ")
        if moved.empty:
            return (f"The {n} live trials are identical to the shipped rows, digit for digit, in all {len(d)} "
                    f"measures: this computer does its floating point exactly like the one that wrote the "
                    f"table; {dec}.")
        m = moved["max_rel"].idxmax()
        r = moved.loc[m]
        digits = max(1, int(np.floor(-np.log10(r.max_rel))))
        verdict = ("all within" if bool(d["within"].all()) else "NOT all within")
        return (f"The {n} live trials match the shipped rows up to round-off. {len(d) - len(moved)} of {len(d)} "
                f"measures are identical digit for digit; {len(moved)} ({', '.join(moved.index)}) differ in a late "
                f"digit. The largest difference is in {m} (participant {r.participant}, {r.condition}): "
                f"{r.fresh:.10g} here against {r.shipped:.10g} shipped, so the two agree to about {digits} "
                f"significant digits, a difference of about one part in {_in_words(1 / r.max_rel)}. The computer "
                f"that wrote the table rounds its floating point slightly differently (another BLAS kernel); the "
                f"accepted difference is {self.safety:g} times the largest measured between BLAS kernels "
                f"({r.tolerance:.2g} for {m}): {verdict}; {dec}.")


def _in_words(x: float) -> str:
    """1.7e6 -> 'two million' (one significant figure, for a reader)."""
    names = ((1e12, "trillion"), (1e9, "billion"), (1e6, "million"), (1e3, "thousand"))
    for size, name in names:
        if x >= size:
            return f"{x / size:.0f} {name}" if x / size >= 10 else f"{x / size:.1g} {name}"
    return f"{x:.0f}"


def _ordinal(k: int) -> str:
    return f"{k}{'th' if 10 <= k % 100 <= 20 else {1: 'st', 2: 'nd', 3: 'rd'}.get(k % 10, 'th')}"


def compare_with_shipped(fresh: pd.DataFrame, fixed: bool = False, **kw) -> Comparison:
    """:class:`Comparison` of fresh trials of the default study (seed 0) with the same rows of the
    shipped table (``fixed``: the fixed-order one)."""
    from . import design as study

    _checks.table(fresh, "fresh", ("participant", "condition"))
    shipped = study.load_fixed_order_study() if fixed else study.load_default_study()
    keys = set(zip(fresh.participant, fresh.condition))
    rows = shipped[[k in keys for k in zip(shipped.participant, shipped.condition)]]
    return Comparison(fresh, rows, **kw)


def model_differences(a, b, spread: dict | None = None, safety: float = SAFETY) -> list[str]:
    """Coefficients of two response models (dicts or ResponseModel) beyond the measured refit tolerance."""
    for name, m in (("a", a), ("b", b)):
        try:
            ok = hasattr(m["instruments"], "keys")
        except (TypeError, KeyError, IndexError):
            ok = False
        if not ok:
            raise ValueError(f"{name} = {_checks.short(m)} is invalid: must be a response model (a ResponseModel "
                             "or its dict, with 'instruments')")
    tol = model_tolerances(spread, safety)
    return [f"{ins} {key}: |difference| {d:.3g} > tolerance {tol[ins]:.3g}"
            for (ins, key), d in _coefficient_diffs(a, b).items() if d > tol[ins]]


def _coefficient_diffs(a, b) -> dict:
    """Largest |a - b| per (instrument, coefficient) (beta and tau over their entries)."""
    out = {}
    for ins in a["instruments"]:
        for key in COEFFICIENTS:
            x, y = a["instruments"][ins][key], b["instruments"][ins][key]
            if isinstance(x, dict):
                if set(x) != set(y):
                    raise AssertionError(f"{ins} {key}: entries {sorted(x)} vs {sorted(y)}")
                out[(ins, key)] = max(abs(float(x[k]) - float(y[k])) for k in x)
            else:
                out[(ins, key)] = abs(float(x) - float(y))
    return out


# --------------------------------------------------------------------------- the measurement
def _run_one(n_williams: int, n_fixed: int, seed: int, out: Path) -> None:
    """One kernel (this process's environment): the trials, the refits and the decisions, to ``out``."""
    from .. import stats
    from . import calibration, response
    from . import design as study

    t0 = time.perf_counter()
    paper, model = stats.load_paper(), response.load_model()
    shipped = study.load_default_study()
    williams = study.run_study(n_williams, seed, workers=1, model=model, progress=False)
    fixed = (study.run_study(n_fixed, seed, workers=1, model=model, progress=False, order="fixed")
             if n_fixed else None)
    refit_same = calibration.calibrate(shipped, paper)           # the same table, this kernel
    fresh_rows = set(zip(williams.participant, williams.condition))
    cols = [c for c in shipped.columns if c in williams.columns]
    spliced = pd.concat([shipped[[k not in fresh_rows for k in zip(shipped.participant, shipped.condition)]][cols],
                         williams[cols]]).sort_values(["participant", "condition"]).reset_index(drop=True)
    refit_spliced = calibration.calibrate(spliced, paper)        # as REFIT_COMMAND would, these trials re-run here
    result = {"williams": williams, "fixed": fixed, "model_same_table": refit_same.to_dict(),
              "decisions_fresh": decisions(williams, paper),
              "decisions_same_table": decisions(response.rescore(shipped, refit_same, 0), paper),
              "decisions_refit": decisions(response.rescore(spliced, refit_spliced, 0), paper),
              "blas": blas_info(), "machine": machine_info(), "seconds": time.perf_counter() - t0}
    pd.to_pickle(result, out)


def _env(kernel: str, threads: int) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    env.update({k: str(threads) for k in THREAD_VARS}, PYTHONHASHSEED="0", MPLBACKEND="Agg")
    if kernel != "default":
        env["OPENBLAS_CORETYPE"] = kernel
    return env


def _child(kernel: str, threads: int, args, folder: Path) -> tuple[str, dict | str]:
    out = folder / f"{kernel}_{threads}.pkl"
    cmd = [sys.executable, "-m", "hrc.study.reproducibility", "_one", "--participants", str(args.participants),
           "--fixed-participants", str(args.fixed_participants), "--seed", str(args.seed), "--to", str(out)]
    proc = subprocess.run(cmd, env=_env(kernel, threads), capture_output=True, text=True)
    if proc.returncode != 0:               # e.g. a kernel this CPU cannot run (illegal instruction)
        return kernel, f"failed (exit {proc.returncode}): {proc.stderr.strip()[-300:]}"
    return kernel, pd.read_pickle(out)


def _spread(ref: dict, others: dict) -> dict:
    """Per measure over every other kernel and both orders: largest differences and the worst trial."""
    best: dict = {}
    for name, res in others.items():
        for table in ("williams", "fixed"):
            if ref[table] is None:
                continue
            a, b = _aligned(res[table], ref[table])
            for k in KEYS:
                if k in a.columns and not (a[k] == b[k]).all():
                    raise AssertionError(f"kernel {name}: the {table} trials' {k} differ from the default's")
            d = differences(a, b)
            for m, r in d.iterrows():
                cur = best.setdefault(m, {"max_abs": 0.0, "max_rel": 0.0, "trials_differing": 0, "comparisons": 0,
                                          "worst": None})
                cur["trials_differing"] += int(r.trials_differing)
                cur["comparisons"] += int(r.trials)
                cur["max_rel"] = max(cur["max_rel"], float(r.max_rel))
                if r.max_abs > cur["max_abs"] or cur["worst"] is None:
                    cur["max_abs"] = float(r.max_abs)
                    cur["worst"] = {"kernel": name, "order": table, "participant": int(r.participant),
                                    "condition": r.condition, "default": r.shipped, "other": r.fresh}
    return best


def _share_of_step(coeffs: dict) -> float:
    from .questionnaires import QUESTIONNAIRES

    return max(v["max_abs"] / QUESTIONNAIRES[ins].step for ins, keys in coeffs.items() for v in keys.values())


def _max_diffs(pairs) -> dict:
    coeffs: dict = {}
    for a, b in pairs:
        for (ins, key), d in _coefficient_diffs(a, b).items():
            c = coeffs.setdefault(ins, {}).setdefault(key, {"max_abs": 0.0})
            c["max_abs"] = max(c["max_abs"], d)
    return coeffs


def perturbed_refits(measures: dict, draws: int = 4, seed: int = 0) -> dict:
    """How far ``calibrate`` moves when the shipped table's measures move by the trial spread: each
    measure that moved between kernels is multiplied by 1 + its measured max_rel x U(-1, 1), ``draws``
    times, and refit (a second estimate of what another machine's refit does, beside the kernels')."""
    from .. import stats
    from . import calibration
    from . import design as study

    if not (isinstance(measures, dict) and all(isinstance(s, dict) and "max_rel" in s for s in measures.values())):
        raise ValueError(f"measures = {_checks.short(measures)} is invalid: must be the measured spread's 'measures' "
                         "({measure: {'max_rel': ...}})")
    draws = _checks.count(draws, "draws", 1, 1000)
    table, paper = study.load_default_study(), stats.load_paper()
    base = calibration.calibrate(table, paper).to_dict()
    rng = np.random.default_rng(seed)
    pairs = []
    for _ in range(draws):
        noisy = table.copy()
        for m, s in measures.items():
            if s["max_rel"] > 0 and m in noisy.columns:
                noisy[m] = noisy[m] * (1 + s["max_rel"] * rng.uniform(-1, 1, len(noisy)))
        pairs.append((calibration.calibrate(noisy, paper).to_dict(), base))
    coeffs = _max_diffs(pairs)
    return {"draws": draws, "coefficients": coeffs, "max_share_of_step": _share_of_step(coeffs)}


def _calibration_spread(ref: dict, others: dict, measures: dict) -> dict:
    coeffs = _max_diffs((res["model_same_table"], ref["model_same_table"]) for res in others.values())
    perturbed = perturbed_refits(measures)
    return {"table": "hrc/assets/study_default.csv (the same table under every kernel)",
            "coefficients": coeffs, "kernels_max_share_of_step": _share_of_step(coeffs),
            "perturbed_table": perturbed,
            "max_share_of_step": max(_share_of_step(coeffs), perturbed["max_share_of_step"]),
            "note": "max |difference| of each coefficient; shares are of the instrument's answer step "
                    "(workload 5, trust 1, usability 1)"}


def default_vs_shipped(williams: pd.DataFrame, spread: dict) -> dict:
    """The default kernel's trials against the shipped rows (both scored alike), within the spread just
    measured? (On the machine that wrote the tables: identical.)"""
    _checks.table(williams, "williams", ("participant", "condition"))
    same = compare_with_shipped(williams, spread={"measures": spread})
    return {"max_abs": {m: float(r.max_abs) for m, r in same.diff.iterrows()},
            "identical": bool((same.diff["max_abs"] == 0).all()), "within_tolerance": same.ok,
            "decisions_differ": same.decisions_differ}


def measure(args) -> dict:
    """Run every kernel (subprocesses, ``args.jobs`` at a time) and compare each with the default."""
    need = ("kernels", "reuse", "jobs", "participants", "fixed_participants", "seed", "argv")
    if not all(hasattr(args, a) for a in need):
        raise ValueError(f"args = {_checks.short(args)} is invalid: must be main()'s parsed arguments of "
                         f"`measure` (with {', '.join(need)})")

    kernels = list(dict.fromkeys(["default", *args.kernels]))
    t0 = time.perf_counter()
    if args.reuse is not None:             # the kernels' results of an earlier run (its _one outputs)
        results = {k: pd.read_pickle(args.reuse / f"{k}_1.pkl") for k in kernels}
    else:
        with tempfile.TemporaryDirectory(prefix="hrc_xmachine_") as tmp, ThreadPoolExecutor(args.jobs) as pool:
            results = dict(pool.map(lambda k: _child(k, 1, args, Path(tmp)), kernels))
    failed = {k: v for k, v in results.items() if isinstance(v, str)}
    if "default" in failed:
        raise RuntimeError(f"the default kernel's run failed: {failed['default']}")
    ref = results["default"]
    arch = {k: [b["architecture"] for b in v["blas"]] for k, v in results.items() if k not in failed}
    others = {k: v for k, v in results.items() if k not in failed and k != "default" and arch[k] != arch["default"]}
    if not others:
        raise RuntimeError(f"no kernel other than the default could run: {failed or arch}")
    dec = {}
    for part in ("decisions_fresh", "decisions_same_table", "decisions_refit"):
        dec[part] = {k: [q for q in ref[part].index if v[part].get(q) != ref[part][q]] for k, v in others.items()}
    spread = _spread(ref, others)
    vs_shipped = default_vs_shipped(ref["williams"], spread)
    return {
        "what": "how far the study's trial measures and the response-model refit move between BLAS kernels "
                "(OPENBLAS_CORETYPE) on one machine; hrc.study.reproducibility.tolerances = SAFETY x max_abs",
        "command": " ".join(["python -m hrc.study.reproducibility measure", *args.argv]),
        "arguments": {"participants": args.participants, "fixed_participants": args.fixed_participants,
                      "seed": args.seed, "kernels": kernels},
        "machine": ref["machine"], "params_sha256": params_sha256(), "code_sha256": code_sha256(),
        "kernels": {k: ({"blas": v["blas"], "seconds": round(v["seconds"], 1)} if not isinstance(v, str)
                        else {"failed": v}) for k, v in results.items()},
        "kernels_compared": sorted(others),
        "kernels_same_as_default": sorted(k for k in results if k not in failed and k != "default" and k not in others),
        "trials": {"williams": len(ref["williams"]), "fixed": 0 if ref["fixed"] is None else len(ref["fixed"])},
        "measures": spread,
        "calibration": _calibration_spread(ref, others, spread),
        "decisions": {"count": {p: int(len(ref[p])) for p in dec}, "differing": dec,
                      "all_equal": all(not v for d in dec.values() for v in d.values()),
                      "parts": {"decisions_fresh": "the fresh Williams trials, scored with the shipped model",
                                "decisions_same_table": "the shipped 20-participant table scored with the model "
                                                        "refit on it under this kernel",
                                "decisions_refit": "the shipped table with the fresh trials in place of their rows, "
                                                   "refit and scored under this kernel (what the refit command "
                                                   "would write)"}},
        "default_vs_shipped_rows": vs_shipped,
        "seconds": round(time.perf_counter() - t0, 1),
    }


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m hrc.study.reproducibility",
                                description="measure how far the study moves between BLAS kernels")
    sub = p.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("measure", help="run the trials under several OpenBLAS kernels and write the spread (JSON)")
    o = sub.add_parser("_one", help=argparse.SUPPRESS)
    for q in (m, o):
        q.add_argument("--participants", type=int, default=4, metavar="K",
                       help="first K participants of the default study (Williams order): integer >= 2 (default 4)")
        q.add_argument("--fixed-participants", type=int, default=2, metavar="F",
                       help="and the first F in the fixed order: integer >= 0 (default 2)")
        q.add_argument("--seed", type=int, default=0, metavar="S", help="study seed (default 0, the shipped one)")
    m.add_argument("--kernels", type=lambda s: [k for k in s.split(",") if k], default=None, metavar="A,B",
                   help="OpenBLAS kernels besides the default (default for this machine: "
                        + "; ".join(f"{a}: {','.join(k[1:])}" for a, k in KERNELS.items()) + ")")
    m.add_argument("--jobs", type=int, default=2, metavar="J", help="kernels run at a time (default 2)")
    m.add_argument("--out", type=Path, required=True, metavar="FILE", help="JSON file to write")
    m.add_argument("--reuse", type=Path, default=None, help=argparse.SUPPRESS)   # a folder of _one results
    o.add_argument("--to", type=Path, required=True)
    return p


def main(argv=None) -> int:
    if argv is not None and (not isinstance(argv, (list, tuple)) or not all(isinstance(a, str) for a in argv)):
        raise ValueError(f"argv = {_checks.short(argv)} is invalid: must be a list of strings (the options) or None")
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser().parse_args(argv)
    if args.participants < 2 or args.fixed_participants < 0 or args.seed < 0:
        print("--participants must be >= 2, --fixed-participants >= 0, --seed >= 0", file=sys.stderr)
        return 2
    if args.cmd == "_one":
        _run_one(args.participants, args.fixed_participants, args.seed, args.to)
        return 0
    if args.out.is_dir() or not args.out.parent.is_dir():
        print(f"--out {args.out} is invalid: must be a file in an existing folder", file=sys.stderr)
        return 2
    if args.jobs < 1:
        print("--jobs must be >= 1", file=sys.stderr)
        return 2
    args.kernels = KERNELS.get(platform.machine(), ("default",))[1:] if args.kernels is None else args.kernels
    args.argv = [a for i, a in enumerate(argv[1:]) if a != "--reuse" and (i == 0 or argv[i] != "--reuse")]
    result = measure(args)
    tmp = args.out.with_name(f".{args.out.name}.tmp")
    tmp.write_text(json.dumps(result, indent=1, default=str) + "\n")
    os.replace(tmp, args.out)
    worst = max(result["measures"].items(), key=lambda kv: kv[1]["max_rel"])
    print(f"wrote {args.out} in {result['seconds']:.0f} s: kernels {', '.join(result['kernels_compared'])} against "
          f"the default; largest relative difference {worst[1]['max_rel']:.3g} ({worst[0]}); refit moves a "
          f"coefficient by up to {result['calibration']['max_share_of_step']:.3g} of an answer step; "
          f"decisions all equal: {result['decisions']['all_equal']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
