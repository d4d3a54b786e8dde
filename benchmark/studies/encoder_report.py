"""The shipped encoders side by side: held-out PSNR and linear-probe R² (one file, one figure).

``hfbench encoder compare`` evaluates every named encoder on the same fresh frames of its
training scenarios and of the scenario it never saw (``s_bends`` for the shipped weights),
writes the numbers as JSON and draws them as one figure. README and report quote this file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

# The three numbers the comparison reports, each on frames of the held-out scenario.
HELDOUT_METRICS = (
    ("holdout_psnr", "reconstruction PSNR [dB]"),
    ("lateral_r2_holdout", "lateral offset, probe R²"),
    ("heading_error_r2_holdout", "heading error, probe R²"),
)


def compare_encoders(names: list[str], frames_per_scenario: int, seed: int) -> dict[str, Any]:
    """Evaluate encoders on identical frames.

    Args:
        names: Weights names or ``.pt`` paths; all must share training and held-out
            scenarios and camera (else their held-out numbers are not comparable).
        frames_per_scenario: Fresh frames per scenario [frames], >= 1.
        seed: Seed of the frames (distinct from the training seed by construction of
            ``hfbench.encoders.evaluate``).

    Returns:
        ``{"holdout", "scenarios", "frames_per_scenario", "seed", "encoders": {name:
        {"state_weight", "sha256", "metrics"}}}``.

    Raises:
        UserError: Unknown weights, or encoders trained on different scenarios.
    """
    from hfbench.encoders.autoencoder import encoder_identity, load_encoder, read_metadata
    from hfbench.encoders.evaluate import evaluate_encoder
    from hfbench.scenarios.common.errors import UserError

    metas = {name: read_metadata(name) for name in names}
    splits = {(tuple(m["scenarios"]), m.get("holdout")) for m in metas.values()}
    if len(splits) != 1:
        raise UserError("encoders trained on different scenarios cannot be compared")
    scenarios, holdout = splits.pop()
    out: dict[str, Any] = {
        "holdout": holdout,
        "scenarios": list(scenarios),
        "frames_per_scenario": frames_per_scenario,
        "seed": seed,
        "encoders": {},
    }
    for name, meta in metas.items():
        height, width, _ = meta["input_size"]
        encoder = load_encoder(name, (height, width), meta["latent_size"])
        metrics = evaluate_encoder(encoder, frames_per_scenario, seed=seed)
        out["encoders"][name] = {
            "state_weight": meta.get("state_weight"),
            "sha256": encoder_identity(name)[1],
            "metrics": metrics,
        }
    return out


def draw_comparison(document: dict[str, Any], path: Path) -> None:
    """One figure: a panel per held-out metric, a bar per encoder; written to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(document["encoders"])
    fig, axes = plt.subplots(1, len(HELDOUT_METRICS), figsize=(9, 3))
    for ax, (key, label) in zip(axes, HELDOUT_METRICS, strict=True):
        values = [document["encoders"][n]["metrics"][key] for n in names]
        bars = ax.bar(names, values, color=["#4c72b0", "#dd8452", "#55a868"][: len(names)])
        ax.bar_label(bars, fmt="%.2f")
        ax.set_title(label, fontsize=9)
        if key != "holdout_psnr":
            ax.set_ylim(min(0.0, *values) - 0.05, 1.05)
    fig.suptitle(f"encoders on frames of {document['holdout']} (never seen in training)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
