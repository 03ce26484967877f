"""API prices per model (USD per million tokens) and the cost of token counts.

Defaults are the paper's Table 6 ("Replacement of VLMs", tab:vlm_replacement): GPT-4o
$5/$15, Qwen3-VL-32B $0.16/$0.65, Qwen3.5-27B $0.08/$0.67, Qwen3.5-35B $0.06/$0.44,
Qwen3.5-397B $0.17/$1.00 (input/output).
Model names are matched case-insensitively, without an "organisation/" prefix, exactly or via
the alias list (served names such as "Qwen/Qwen3-VL-32B-Instruct"); set your own with
:meth:`PriceTable.set`. Unknown models cost nothing and are counted as unpriced.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from acejax.perception.errors import PerceptionConfigError


@dataclass(frozen=True)
class Price:
    input_per_m: float
    output_per_m: float

    def __post_init__(self):
        if not (self.input_per_m >= 0 and self.output_per_m >= 0):
            raise PerceptionConfigError(f"Price{(self.input_per_m, self.output_per_m)}: "
                                        "prices must be >= 0")

    def cost(self, tokens_in: int, tokens_out: int) -> float:
        return (tokens_in * self.input_per_m + tokens_out * self.output_per_m) / 1e6


PAPER_PRICES: dict[str, Price] = {
    "gpt-4o": Price(5.00, 15.00),
    "qwen3-vl-32b": Price(0.16, 0.65),
    "qwen3.5-27b": Price(0.08, 0.67),
    "qwen3.5-35b": Price(0.06, 0.44),
    "qwen3.5-397b": Price(0.17, 1.00),
}
ALIASES: dict[str, str] = {
    "qwen3-vl-32b-instruct": "qwen3-vl-32b",
    "qwen3.5-35b-a3b": "qwen3.5-35b",
    "qwen3.5-397b-a17b": "qwen3.5-397b",
}


def normalize_model(name: str) -> str:
    """Lower-case model name without an "org/" prefix."""
    return name.strip().lower().rsplit("/", 1)[-1]


class PriceTable:
    """Model -> :class:`Price`; a settable copy of :data:`PAPER_PRICES` by default."""

    def __init__(self, prices: Mapping[str, Price | tuple[float, float]] | None = None,
                 aliases: Mapping[str, str] | None = None):
        self._prices: dict[str, Price] = {}
        self._aliases = {normalize_model(k): normalize_model(v)
                         for k, v in (ALIASES if aliases is None else aliases).items()}
        for model, p in (PAPER_PRICES if prices is None else prices).items():
            self.set(model, *((p.input_per_m, p.output_per_m) if isinstance(p, Price) else p))

    def set(self, model: str, input_per_m: float, output_per_m: float) -> None:
        self._prices[normalize_model(model)] = Price(float(input_per_m), float(output_per_m))

    def get(self, model: str) -> Price | None:
        m = normalize_model(model)
        return self._prices.get(m) or self._prices.get(self._aliases.get(m, ""))

    def cost(self, model: str, tokens_in: int, tokens_out: int) -> float | None:
        """USD for the token counts, or None for an unpriced model."""
        p = self.get(model)
        return None if p is None else p.cost(tokens_in, tokens_out)

    def as_dict(self) -> dict[str, tuple[float, float]]:
        return {m: (p.input_per_m, p.output_per_m) for m, p in sorted(self._prices.items())}
