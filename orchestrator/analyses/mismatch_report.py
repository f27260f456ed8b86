"""The report's model-mismatch section: ``campaigns/mismatch.toml`` on Dask, its table, where each claim stops holding.

Every case of the campaign runs a paper scenario with the observers' and the controller's model
parameters moved off the plant's (or an unmodelled sensor bias, or the filters started off the true
value). Each run is labelled matched or mismatched from its parameters
(:func:`~.scenario_facts.match_label`) and its scenario's expectations (``[expect]``, the paper's claims) are evaluated in the worker. The
section lists, per case, the tracking and estimate errors and the claims not met, and then, per claim
and mismatched parameter, the smallest mismatch at which the claim stops holding.
"""
from __future__ import annotations

import math
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = ROOT / "campaigns" / "mismatch.toml"
QUICK_STOP = 10.0  # s per run with --quick: the pipeline, not the claims


def _fmt(x, digits=3, scale=1.0, unit=""):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{scale * x:.{digits}g}{unit}"


def _estimate_errors(metrics_row: dict) -> str:
    v = metrics_row.get("estimate_rms_final")
    return _fmt(v, 3, 100.0, " %")


def case_table(rows: list) -> list:
    lines = ["| case | scenario | model | initial estimate | tracking RMS [deg] | estimate RMS, last window | "
             "detection delay [s] | false alarms | claims not met |", "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: r["run"]):
        claims = r.get("expectations") or {}
        failed = [f"{what} ({text})" for what, (text, met) in claims.items() if met is False]
        status = "" if r.get("status") == "completed" else f"run {r.get('status')}: {str(r.get('error', ''))[:120]}"
        lines.append(f"| {r['case']} | {r['scenario']} | {r.get('model', '-')} | {r.get('initial_estimate') or 'true value'} | "
                     f"{_fmt(r.get('tracking_rms_deg'))} | {_estimate_errors(r)} | {r.get('detection_delays', '-')} | "
                     f"{r.get('false_alarms', '-')} | {status or ('; '.join(failed) if failed else 'none')} |")
    return lines


def _met(r, what):
    return (r.get("expectations") or {}).get(what, [None, None])[1]


def where_claims_stop(rows: list) -> list:
    """Per scenario and claim: the mismatches that break it (a swept parameter at its smallest |percent| per
    sign, or a single case by its label) and those it survives."""
    lines = []
    for stem in sorted({r["scenario"] for r in rows}):
        mine = [r for r in rows if r["scenario"] == stem and r.get("status") == "completed"]
        base = [r for r in mine if r.get("parameter") is None]
        singles = [r for r in mine if r.get("parameter") is not None and r.get("percent") is None]
        families = list(dict.fromkeys(r["parameter"] for r in mine if r.get("percent") is not None))
        lines += [f"**{stem}**", ""]
        for what in dict.fromkeys(w for r in mine for w in (r.get("expectations") or {})):
            held = [_met(r, what) for r in base]
            breaks, holds = [], []
            for param in families:
                fam = sorted((r for r in mine if r.get("parameter") == param and r.get("percent") is not None),
                             key=lambda r: r["percent"])
                fails = [r["percent"] for r in fam if _met(r, what) is False]
                ok = [r["percent"] for r in fam if _met(r, what) is True]
                if fails:
                    neg, pos = [p for p in fails if p < 0], [p for p in fails if p > 0]
                    at = " and ".join(x for x in (f"{max(neg):+g} %" if neg else "", f"{min(pos):+g} %" if pos else "") if x)
                    breaks.append(f"{param} at {at}" + (f" (holds at {', '.join(f'{p:+g}' for p in ok)} %)" if ok else ""))
                elif ok:
                    holds.append(f"{param} {', '.join(f'{p:+g}' for p in ok)} %")
            breaks += [r["case"] for r in singles if _met(r, what) is False]
            holds += [r["case"] for r in singles if _met(r, what) is True]
            head = ("holds with the matched model" if held and all(m is True for m in held) else
                    "does not hold with the matched model" if any(m is False for m in held) else
                    "not evaluated with the matched model")
            text = f"- {what}: {head}; stops holding with " + ("; ".join(breaks) if breaks else "none of the mismatches")
            if holds:
                text += "; still holds with " + "; ".join(holds)
            lines.append(text)
        lines.append("")
    return lines


def mismatch_section(out: Path, quick: bool, workers: int, progress: bool, log, campaign: Path = CAMPAIGN) -> list:
    from ..campaigns.sweep import run_sweep

    log(f"mismatch campaign: {campaign}")
    res = run_sweep(campaign, out / "mismatch", workers=workers, stop_time=QUICK_STOP if quick else None,
                    progress=progress, plot=False)
    rows = res["rows"]
    failed = sum(r.get("status") != "completed" for r in rows)
    lines = [f"## Model mismatch (`campaigns/{Path(campaign).name}`)", "", res["campaign"].description.strip(), "",
             f"{len(rows)} runs on Dask ({workers} workers) in {res['wall_time']:.0f} s wall, {failed} failed; "
             f"table `mismatch/{res['table'].name}`. 'model' is the label the run's parameters give it: matched "
             "when every model parameter of the observers and the controller equals the plant's.", "",
             *case_table(rows), "", "### Where each claim stops holding", "", *where_claims_stop(rows)]
    return lines + [""]
