import pytest

from acejax.perception.errors import PerceptionConfigError
from acejax.perception.pricing import PAPER_PRICES, Price, PriceTable


def test_paper_prices():
    t = PriceTable()
    assert t.get("gpt-4o") == Price(5.0, 15.0)
    assert t.get("Qwen3-VL-32B") == Price(0.16, 0.65)
    assert t.get("qwen3.5-27b") == Price(0.08, 0.67)
    assert t.get("Qwen3.5-35B") == Price(0.06, 0.44)
    assert t.get("Qwen3.5-397B") == Price(0.17, 1.00)
    assert len(PAPER_PRICES) == 5


def test_served_names_resolve():
    t = PriceTable()
    assert t.get("Qwen/Qwen3-VL-32B-Instruct") == Price(0.16, 0.65)
    assert t.get("Qwen/Qwen3.5-397B-A17B") == Price(0.17, 1.00)
    assert t.get("gpt-4o-mini") is None  # no prefix matching: a different model


def test_cost():
    t = PriceTable()
    # 1000 in, 200 out with GPT-4o: (1000 * 5 + 200 * 15) / 1e6 USD.
    assert t.cost("gpt-4o", 1000, 200) == pytest.approx(0.008)
    assert t.cost("unknown-model", 1000, 200) is None


def test_settable():
    t = PriceTable()
    t.set("gpt-4o", 2.5, 10.0)
    t.set("my/local-model", 0.0, 0.0)
    assert t.cost("gpt-4o", 1_000_000, 0) == pytest.approx(2.5)
    assert t.cost("local-model", 10, 10) == 0.0
    assert PriceTable().get("gpt-4o") == Price(5.0, 15.0)  # the defaults are not shared
    assert PriceTable({"x": (1, 2)}).as_dict() == {"x": (1.0, 2.0)}
    with pytest.raises(PerceptionConfigError):
        t.set("bad", -1, 0)
