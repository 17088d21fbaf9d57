"""Estimate statistical power by simulating the protocol with virtual participants over many seeds.

    softlab power PROTOCOL --effect KEY=VALUE [--effect ...] --participants 10:40[:STEP]
                  --metric M (--within VAR | --between VAR) [--levels A,B] [--cell VAR=LEVEL ...]
                  [--seeds 100] [--alpha 0.05] [--json]

What ``--effect`` means: an override of the protocol, a dotted key and a
value (YAML syntax), applied to every simulated run. The effect is whatever
that key changes in the virtual participants, e.g. for a writer whose
posture multiplies the text height,
``--effect participants.model.postures.fingerpen.size_y=0.9`` (10 % smaller
text with that posture). Several ``--effect`` options combine; none at all
estimates the type-I error rate of the design (the null model).

For every number of participants n (``start:stop[:step]``, inclusive, step
5 by default) and every seed, the protocol runs headless with
``participants.count = n`` through the campaign executor
(``softlab.engine.campaign.run_campaign``), each run in its own store under
``--store-dir``; each run is analysed exactly as ``softlab compare`` would
(``softlab.analysis.stats.compare_trials``). Power is the share of runs
whose test gives p < alpha in a cell, with a 95 % Clopper–Pearson interval.
The noncentral-t power at the mean observed effect size is printed beside
it for reference.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any, Optional

import typer

app = typer.Typer(add_completion=False, rich_markup_mode=None)


def parse_range(text: str) -> list[int]:
    """'10:40' → 10, 15, ..., 40; '10:40:10' → 10, 20, 30, 40; '25' → 25."""
    from softlab.errors import SoftlabError

    try:
        parts = [int(p) for p in text.split(":")]
    except ValueError:
        raise SoftlabError(f"--participants '{text}' is not start:stop[:step]", hint="e.g. --participants 10:40:5") from None
    if len(parts) == 1:
        parts = [parts[0], parts[0], 1]
    elif len(parts) == 2:
        parts.append(5)
    if len(parts) != 3 or parts[0] < 2 or parts[1] < parts[0] or parts[2] < 1:
        raise SoftlabError(f"--participants '{text}' is not start:stop[:step] with 2 ≤ start ≤ stop",
                           hint="e.g. --participants 10:40:5")
    out = list(range(parts[0], parts[1] + 1, parts[2]))
    return out if out[-1] == parts[1] else out + [parts[1]]


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """KEY=VALUE strings → {dotted key: value}, values read as YAML scalars."""
    import yaml

    from softlab.errors import SoftlabError

    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise SoftlabError(f"--effect '{item}' is not KEY=VALUE",
                               hint="e.g. --effect participants.model.postures.fingerpen.size_y=0.9")
        key, _, raw = item.partition("=")
        key = key.strip()
        if not key or any(not p for p in key.split(".")):
            raise SoftlabError(f"--effect '{item}': bad key '{key}'", hint="a dotted key, e.g. method.options.x")
        out[key] = yaml.safe_load(raw)
    return out


def apply_overrides(data: dict, overrides: dict[str, Any]) -> dict:
    """A copy of a protocol mapping with dotted keys set (missing mappings are created)."""
    import copy

    data = copy.deepcopy(data)
    for key, value in overrides.items():
        node = data
        parts = key.split(".")
        for p in parts[:-1]:
            if not isinstance(node.get(p), dict):
                node[p] = {}
            node = node[p]
        node[parts[-1]] = value
    return data


def _run_inprocess(jobs: list[dict], progress) -> list[str]:
    """Sequential fallback where the campaign module is not installed: the same runs, one after another."""
    import yaml

    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    ids = []
    for j in jobs:
        path = Path(j["protocol"])
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        text = yaml.safe_dump(apply_overrides(data, j["overrides"]), sort_keys=False)
        handle = start_run(load_protocol(path, text=text), store=j["store"], seed=j["seed"])
        handle.wait()
        ids.append(handle.run_id)
        progress()
    return ids


def _run_jobs(jobs: list[dict], executor: str, workers: int | None, progress) -> list[str]:
    """Run the simulated studies through the campaign executor."""
    try:
        from softlab.engine.campaign import CampaignJob, run_campaign
    except ImportError:
        return _run_inprocess(jobs, progress)

    cjobs = [CampaignJob(protocol=j["protocol"], seed=j["seed"], store=j["store"], overrides=j["overrides"])
             for j in jobs]
    return run_campaign(cjobs, executor=executor, max_workers=workers, progress=progress)


def _cell_key(cell: dict) -> str:
    return " ".join(f"{k}={v}" for k, v in cell.items()) or "(all)"


class StudyProgress:
    """The count of simulated studies on stderr: rewritten in place (``\\r``) on a terminal; in a log or
    pipe, plain lines at each tenth of the way and at the end, so no carriage returns reach a file."""

    def __init__(self, total: int, stream, quiet: bool = False):
        self.total, self.stream, self.quiet = total, stream, quiet
        self.done = 0
        self._shown = 0  # non-terminal: studies done at the last line written
        try:
            self.tty = bool(stream.isatty())
        except Exception:
            self.tty = False

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except Exception:  # a closed stderr must not stop the simulation
            pass

    def __call__(self, *_args, **_kw) -> None:
        self.done += 1
        if self.quiet:
            return
        if self.tty:
            self._write(f"\rsimulated {self.done}/{self.total} studies")
        elif self.done == self.total or self.done - self._shown >= max(1, self.total // 10):
            self._shown = self.done
            self._write(f"simulated {self.done}/{self.total} studies\n")

    def close(self) -> None:
        if self.quiet:
            return
        if self.tty:
            self._write("\n")
        elif self._shown != self.done:
            self._shown = self.done
            self._write(f"simulated {self.done}/{self.total} studies\n")


@app.command("power")
def power(
    protocol: Path = typer.Argument(..., help="protocol file (virtual participants)"),
    effect: list[str] = typer.Option([], "--effect", "-e", help="KEY=VALUE override that injects the effect"),
    participants: str = typer.Option("10:40", "--participants", "-n", help="start:stop[:step] participants (inclusive)"),
    metric: str = typer.Option(..., "--metric", "-m", help="metric to compare (m.<name> column)"),
    within: Optional[str] = typer.Option(None, "--within", help="within-subject variable (paired test)"),
    between: Optional[str] = typer.Option(None, "--between", help="between-groups variable (independent test)"),
    levels: Optional[str] = typer.Option(None, "--levels", help="two levels A,B of the variable"),
    cell: list[str] = typer.Option([], "--cell", help="only this cell, VAR=LEVEL (repeatable)"),
    seeds: int = typer.Option(100, "--seeds", min=1, help="simulated studies per number of participants"),
    seed: Optional[int] = typer.Option(None, "--seed", help="first seed (default: the protocol's)"),
    alpha: float = typer.Option(0.05, "--alpha", help="significance level"),
    executor: str = typer.Option("process", "--executor", help="campaign executor (process, inprocess, ...)"),
    workers: Optional[int] = typer.Option(None, "--workers", help="parallel workers (default: the executor's)"),
    store_dir: Optional[Path] = typer.Option(None, "--store-dir", help="keep the simulated runs' stores here"),
    as_json: bool = typer.Option(False, "--json", help="print the result as JSON"),
) -> None:
    """Probability of detecting an injected effect for each number of participants, by simulation."""
    import yaml

    from softlab.analysis.stats import binomial_interval, compare_trials, power_independent_t, power_paired_t
    from softlab.errors import SoftlabError
    from softlab.protocol.loader import load_protocol

    if (within is None) == (between is None):
        raise SoftlabError("give exactly one of --within VAR or --between VAR")
    ns = parse_range(participants)
    overrides = parse_overrides(effect)
    loaded = load_protocol(protocol)  # bad protocol: located errors, exit 2
    if loaded.protocol.participants.kind != "virtual":
        raise SoftlabError("power simulation needs virtual participants", hint="participants: {kind: virtual}")
    if loaded.protocol.participants.ids is not None:
        raise SoftlabError("this protocol lists participant ids; power varies participants.count",
                           hint="use participants: {count: N} in a copy of the protocol")
    data = yaml.safe_load(loaded.text)
    # check the overrides once, with located errors, before any run starts
    text = yaml.safe_dump(apply_overrides(data, {**overrides, "participants.count": ns[0]}), sort_keys=False)
    load_protocol(protocol, text=text)
    wanted = {}
    for c in cell:
        k, _, v = c.partition("=")
        if not v:
            raise SoftlabError(f"--cell '{c}' is not VAR=LEVEL", hint="e.g. --cell figure=ciao")
        wanted[k.strip()] = v.strip()
    from softlab.protocol.seeds import check_seed

    base_seed = loaded.protocol.seed if seed is None else check_seed(seed, "--seed")
    check_seed(base_seed + seeds - 1, f"--seed {base_seed} + --seeds {seeds} - 1 (the last seed)")
    tmp = None
    if store_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="softlab-power-")
        store_dir = Path(tmp.name)
    store_dir.mkdir(parents=True, exist_ok=True)
    jobs = []
    for n in ns:
        for s in range(seeds):
            jobs.append({"protocol": str(protocol), "seed": base_seed + s, "n": n,
                         "store": str(store_dir / f"power-n{n}-s{base_seed + s}.sqlite"),
                         "overrides": {**overrides, "participants.count": n}})
    progress = StudyProgress(len(jobs), sys.stderr, quiet=as_json)
    try:
        run_ids = _run_jobs(jobs, executor, workers, progress)
        progress.close()
        from softlab.store.read import read_store

        tally: dict[tuple[int, str], dict] = {}
        lv = [x.strip() for x in levels.split(",")] if levels else None
        for job, rid in zip(jobs, run_ids):
            reader = read_store(job["store"])
            try:
                df = reader.trials(rid)
            finally:
                reader.close()
            rows = compare_trials(df, metric, within=within, between=between, levels=lv, alpha=alpha)
            for r in rows:
                if any(str(r["cell"].get(k)) != v for k, v in wanted.items()):
                    continue
                key = (job["n"], _cell_key(r["cell"]))
                t = tally.setdefault(key, {"participants": job["n"], "cell": r["cell"], "runs": 0, "rejected": 0,
                                           "d": [], "n_a": [], "n_b": []})
                t["runs"] += 1
                p = r["p"]
                t["rejected"] += int(p is not None and p < alpha)
                if r["d"] is not None and math.isfinite(r["d"]):
                    t["d"].append(r["d"])
                t["n_a"].append(r["n_a"])
                t["n_b"].append(r["n_b"])
    finally:
        if tmp is not None:
            tmp.cleanup()
    out_rows = []
    for (n, _), t in sorted(tally.items(), key=lambda kv: (kv[0][0], kv[0][1])):
        lo, hi = binomial_interval(t["rejected"], t["runs"], 0.95)
        d_mean = sum(t["d"]) / len(t["d"]) if t["d"] else float("nan")
        if within:
            ref = power_paired_t(d_mean, round(sum(t["n_a"]) / len(t["n_a"])), alpha) if t["d"] else float("nan")
        else:
            ref = power_independent_t(d_mean, round(sum(t["n_a"]) / len(t["n_a"])),
                                      round(sum(t["n_b"]) / len(t["n_b"])), alpha) if t["d"] else float("nan")
        out_rows.append({"participants": n, "cell": t["cell"], "runs": t["runs"], "rejected": t["rejected"],
                         "power": t["rejected"] / t["runs"], "ci_low": lo, "ci_high": hi, "d_mean": d_mean,
                         "noncentral_t_power": ref})
    result = {"protocol": str(protocol), "metric": metric, "design": "within" if within else "between",
              "variable": within or between, "effect": overrides, "alpha": alpha, "seeds": seeds, "rows": out_rows}
    if as_json:
        typer.echo(json.dumps(result, indent=2, default=lambda o: None))
        return
    eff = ", ".join(f"{k}={v}" for k, v in overrides.items()) or "none (the protocol as written)"
    typer.echo(f"power of {metric} ({'within' if within else 'between'} {within or between}), effect: {eff}, "
               f"alpha {alpha}, {seeds} simulated studies per n")
    head = f"{'n':>4}  {'cell':<28} {'power':>6}  {'95% CI':<13} {'mean d':>7}  {'noncentral t':>12}"
    typer.echo(head)
    for r in out_rows:
        ci = f"{r['ci_low']:.2f}–{r['ci_high']:.2f}"
        typer.echo(f"{r['participants']:>4}  {_cell_key(r['cell']):<28} {r['power']:>6.2f}  {ci:<13} "
                   f"{r['d_mean']:>7.2f}  {r['noncentral_t_power']:>12.2f}")
