"""The paper's claims about its figs. 2-3 (omega = 1.41, 3.64, 3.644 rad/s ...), checked against
sweeps of the seed's oscillator (``claims_report``)."""

from __future__ import annotations

import numpy as np

from vibro.dynamics.poincare import PERIOD_RTOL
from vibro.sweeps.classify import Agreement, agreement, category, classify, windows
from vibro.sweeps.labels import chaos_threshold
from vibro.sweeps.result import SweepResult


def claims_report(results: dict[str, SweepResult]) -> str:
    """Markdown: for each of the paper's claims about figs. 2-3, what each sweep found."""
    lines = [
        "# The paper's claims against the sweeps",
        "",
        f"Classification: `vibro.sweeps.classify` (period to {PERIOD_RTOL:g} of the state scale or the "
        "engine's own error, LLE threshold "
        + ", ".join(f"{chaos_threshold(r):g} 1/s" for r in results.values())
        + ").",
        "",
    ]
    for name, result in results.items():
        omega = result.omega
        labels = classify(result)
        cats = category(labels)
        lines += [f"## {name}", ""]

        below = omega < 1.41
        periodic = cats[below] == "periodic"
        verdict = "holds" if periodic.all() else "fails"
        lines.append(
            f"- *Periodic for omega < 1.41*: {verdict}: {periodic.sum()} of {below.sum()} frequencies "
            f"periodic{_exceptions(omega[below], labels[below], ~periodic)}."
        )
        near = (omega >= 1.37) & (omega <= 1.47)
        first = _first(omega, labels, lambda label: label != "period-1")
        lines.append(
            "- *Transition at 1.41-1.43*: labels near it: "
            + ", ".join(f"{w:.2f} {label}" for w, label in zip(omega[near], labels[near], strict=True))
            + f"; the first frequency that is not period-1 is {first}."
        )
        at = np.argmin(np.abs(omega - 3.64))
        verdict = "holds" if cats[at] == "periodic" else "fails"
        lines.append(
            f"- *omega = 3.64 is periodic*: {verdict}: {omega[at]:.2f} is {labels[at]} "
            f"(LLE {result.lle[at]:+.3f} 1/s)."
        )
        beyond = omega > 3.644
        chaotic = cats[beyond] == "chaotic"
        share = chaotic.mean() if beyond.any() else float("nan")
        verdict = "holds" if share > 0.9 else "fails"
        chaos = [w for w in windows(omega[beyond], cats[beyond]) if w.label == "chaotic"]
        lines.append(
            f"- *Chaos from 3.644 to 7*: {verdict}: {chaotic.sum()} of {beyond.sum()} frequencies "
            f"({100 * share:.0f} %) chaotic; chaotic windows: "
            + (", ".join(f"{w.start:.2f}-{w.stop:.2f}" for w in chaos) or "none")
            + "."
        )
        lines.append("")
    if len(results) == 2:
        (a, ra), (b, rb) = results.items()
        agree = agreement(ra, rb)
        same, raw = agree.same_category, classify(ra) == classify(rb)
        lines += [
            "## Agreement",
            "",
            f"{a} and {b} give the same category (periodic / chaotic / quasi-periodic) at "
            f"{same.sum()} of {same.size} frequencies ({100 * same.mean():.1f} %), and the same label "
            f"at {agree.same.sum()} ({100 * agree.same.mean():.1f} %) at their common resolution "
            f"({raw.sum()} as labelled). They differ at: "
            + (", ".join(f"{w:.2f} ({x} / {y})" for w, x, y in _differences(ra.omega, agree)) or "none")
            + ".",
            "",
        ]
    return "\n".join(lines)


def _differences(omega, agree: Agreement):
    la, lb = agree.labels
    return [(omega[i], la[i], lb[i]) for i in np.flatnonzero(~agree.same)]


def _exceptions(omega, labels, mask) -> str:
    if not mask.any():
        return ""
    shown = zip(omega[mask], labels[mask], strict=True)
    return " (not: " + ", ".join(f"{w:.2f} {label}" for w, label in shown) + ")"


def _first(omega, labels, predicate) -> str:
    for w, label in zip(omega, labels, strict=True):
        if predicate(label):
            return f"{w:.2f} ({label})"
    return "none"
