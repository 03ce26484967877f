"""Slot sharding: placement on this process's devices, and a 2-device run (a subprocess with 2
forced CPU devices, tests/run/sharded_check.py) against one device and the golden demo
records."""

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acejax.run.sharding import (ShardingError, SlotSharding, per_slot, slot_mesh,
                                 slot_sharding)

ROOT = Path(__file__).resolve().parents[2]


def _tree(B=4):
    return {"pose": jnp.zeros((B, 3)), "grid": {"valid": jnp.ones((B, 5, 5), bool)}}


def test_no_devices_setting_leaves_everything_as_it_is():
    sh = slot_sharding(None, 3)
    tree = _tree(3)
    assert not sh.active and sh.n_devices == 1 and sh.slots is None
    assert sh.place(tree) is tree and sh.replicate(tree) is tree
    assert sh.unsharded(tree) == []
    body = lambda x: x
    assert per_slot(body, None) is body


def test_one_device_mesh_places_every_leaf_on_the_slot_axis():
    sh = slot_sharding(1, 3)
    placed = sh.place(_tree(3))
    dev = jax.local_devices()[0]
    for x in jax.tree_util.tree_leaves(placed):
        assert x.sharding.device_set == {dev}
        assert x.sharding.is_equivalent_to(sh.slots, x.ndim)
    assert sh.unsharded(placed) == []
    np.testing.assert_array_equal(placed["pose"], np.zeros((3, 3)))
    rep = sh.replicate(jnp.arange(6))
    assert rep.sharding.is_fully_replicated
    assert slot_mesh(placed["pose"]) is None  # one device: plain jit
    assert slot_mesh(np.zeros(3)) is None and slot_mesh(jnp.zeros(3)) is None


def test_bad_device_counts_and_leaves_are_refused():
    n = len(jax.local_devices())
    with pytest.raises(ShardingError, match=f"devices={n + 1}.*only {n}"):
        slot_sharding(n + 1, 8 * (n + 1))
    with pytest.raises(ShardingError, match="devices=0"):
        SlotSharding.over(0)
    assert issubclass(ShardingError, ValueError)
    sh = SlotSharding.over(1)
    with pytest.raises(ShardingError, match="same leading slot axis"):
        sh.place({"a": jnp.zeros((4, 2)), "b": jnp.zeros((3,))})
    with pytest.raises(ShardingError, match="same leading slot axis"):
        sh.place({"a": jnp.zeros((4, 2)), "scalar": jnp.float32(1.0)})


@pytest.fixture(scope="module")
def two_devices(tmp_path_factory):
    """Runs the 2-device checks once (about a minute on 2 CPU cores); their report."""
    out = tmp_path_factory.mktemp("sharded")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    proc = subprocess.run([sys.executable, str(ROOT / "tests/run/sharded_check.py"), str(out)],
                          env=env, capture_output=True, text=True, timeout=900)
    report = out / "report.json"
    assert proc.returncode == 0 and report.exists(), proc.stderr[-4000:]
    return json.loads(report.read_text())


def test_device_steps_give_the_same_results_on_two_devices(two_devices):
    """observe, remember, the decision steps, navigate, reset and refill on B=2 slots: same
    results as on one device, outputs split over both devices, no cross-device op compiled."""
    assert two_devices["device"] == "ok", two_devices["device"]


def test_evaluator_records_are_identical_on_two_devices(two_devices):
    """Jobs of the golden demo run sharded over 2 devices give its 1-device records (less who
    paid for each request), and a sharded run killed and resumed gives them in full."""
    assert two_devices["evaluator"] == "ok", two_devices["evaluator"]


def test_batch_that_does_not_split_is_refused(two_devices):
    assert two_devices["errors"] == "ok", two_devices["errors"]


def test_run_command_refuses_devices_this_host_lacks(tmp_path, capsys):
    from acejax import cli
    n = len(jax.local_devices())
    rc = cli.main(["run", "--suite", "demo", "--devices", str(n + 1), "--batch", str(n + 1),
                   "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert rc == 2 and f"devices={n + 1}" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "run").exists()
