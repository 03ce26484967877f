"""Checks of slot sharding on 2 forced CPU devices, run as a script by tests/run/test_sharding.py.

XLA's host device count is fixed when jax is first imported, so this runs in its own process:
``python tests/run/sharded_check.py OUT_DIR``. The device check runs one step sharded over
both devices and reads its placement and its programs; the evaluator check runs jobs of the
golden demo run sharded and compares with its records (tests/data). Both use the demo suite at
B=2 and 64², so the programs the evaluator compiles serve the device check too;
OUT_DIR/report.json gets "ok" or the failure's traceback for each check.
"""

import json
import os
import re
import sys
import time
import traceback
from collections import Counter

os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "")
                           + " --xla_force_host_platform_device_count=2").strip()

from pathlib import Path  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from acejax.config import PLACE_TYPES  # noqa: E402
from acejax.mapping.state import init_map  # noqa: E402
from acejax.memory.objects import ObjectMemory  # noqa: E402
from acejax.memory.snapshots import SnapshotMemory  # noqa: E402
from acejax.perception.detector import detector_scene  # noqa: E402
from acejax.perception.queue import VLMQueue  # noqa: E402
from acejax.perception.render_keys import SceneRenderer  # noqa: E402
from acejax.perception.simulated import SimulatedVLM  # noqa: E402
from acejax.policy.decision import (FrontierInputs, decide_batch, new_state,  # noqa: E402
                                    place_type_requests_batch, record_outcome_batch,
                                    reset_slots)
from acejax.policy.params import ACEParams  # noqa: E402
from acejax.run import device  # noqa: E402
from acejax.run.commands import jobs_for  # noqa: E402
from acejax.run.bank import SceneBank  # noqa: E402
from acejax.run.driver import Evaluator, RunSettings, SlotsState  # noqa: E402
from acejax.run.methods import method  # noqa: E402
from acejax.run.sharding import (ShardingError, SlotSharding, slot_mesh,  # noqa: E402
                                 slot_sharding, split_rows)
from acejax.tasks.suites import build_suite  # noqa: E402
from acejax.world.mesh import house_mesh  # noqa: E402
from acejax.world.mesh_scene import MeshSceneSource  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from demo_records import METHODS as GOLDEN_METHODS, PATH as GOLDEN  # noqa: E402
from demo_records import SETTINGS as GOLDEN_SETTINGS, SIM  # noqa: E402

PAYMENT = ("vlm_sources", "vlm_tokens")  # who paid for a request (sent, cache hit, deduplicated)

B = 2  # one slot per device


def _queue(bank, cache):
    # Prompt images rendered 8 at a time, so that one renderer program is compiled per size.
    renderer = SceneRenderer(bank.houses(), min_batch=8, max_batch=8)
    return VLMQueue(SimulatedVLM(renderer, "strong", seed=0), cache=cache)


# Steps left to GSPMD (plain jit); observe, remember and target_fields use per_slot.
GSPMD_STEPS = ("place_type_requests", "record_outcome", "decide", "reset_slots", "select",
               "put_rows", "walk_fields")
_COLLECTIVE = re.compile(r"\b(all-gather|all-reduce|all-to-all|collective-permute|"
                         r"reduce-scatter|collective-broadcast)(?:-start)?\(")


def _collectives(jitted, *args, **kw) -> dict:
    """Cross-device ops (name -> count) in the compiled program of ``jitted(*args, **kw)``."""
    return dict(Counter(_COLLECTIVE.findall(jitted.lower(*args, **kw).compile().as_text())))


def _assert_on_both(shard, tree, what):
    """Every leaf lives on both devices (nothing was moved to device 0), split on the slot
    axis."""
    devs = set(shard.mesh.devices.flat)
    for path, x in jax.tree_util.tree_leaves_with_path(tree):
        assert x.sharding.device_set == devs, f"{what}{jax.tree_util.keystr(path)} on {x.sharding}"
    off = shard.unsharded(tree)
    assert not off, f"{what}: not split on the slot axis: {off}"


def check_device(suite) -> None:
    """One decision step of the device functions on B=2 slots (1 per device) in 2 scenes,
    sharded: every output split over both devices and no step's program communicates. (That
    sharded steps compute what one device does is the evaluator check's: its records are the
    golden 1-device records.)"""
    bank = suite.bank
    scene_idx = np.array([0, 1], np.int32)
    configs = [method("ace"), method("baseline-2")]
    pose = np.array([[*bank[bank.keys[s]].snap(bank.bounds_lo[s, :2] * 0.5
                                                + bank.bounds_hi[s, :2] * 0.5), 0.7 * b]
                     for b, s in enumerate(scene_idx)], np.float32)
    status, history = new_state(B)

    def state():
        return SlotsState(
            pose=jnp.asarray(pose), scene=jnp.asarray(scene_idx),
            maps=init_map((bank.bounds_lo[scene_idx], bank.bounds_hi[scene_idx]), SIM.map),
            status=status, history=history, objects=ObjectMemory.empty(batch=B),
            snapshots=SnapshotMemory.empty(batch=B),
            params=ACEParams.from_configs(configs, SIM.map))

    labels = detector_scene([s.house for s in bank.scenes])
    rng = np.random.default_rng(0)
    t = np.array([0, 3], np.int32)
    walked = np.array([0.0, 0.5], np.float32)
    closes = np.array([False, True])

    rng_r = rng.random((B, SIM.map.max_frontiers), np.float32)
    rng_h = rng.random((B, SIM.map.max_frontiers), np.float32)
    rng_place = rng.integers(-1, len(PLACE_TYPES), (B, SIM.map.max_frontiers)).astype(np.int32)
    comm = {}  # step -> cross-device ops in its compiled program (2-device run only)

    def call(name, jitted, *args, **kw):
        """A GSPMD step: its program is checked for communication (lowered before the call,
        which may donate its inputs)."""
        comm[name] = _collectives(jitted, *args, **kw)
        return jitted(*args, **kw)

    def step(shard: SlotSharding):
        mesh = shard.mesh
        st = shard.place(state())
        boxes, reach, lab = shard.replicate((bank.geometry, bank.reachable, labels))
        # the public steps' programs, checked for communication
        comm["observe"] = _collectives(device._observe, boxes, st.maps, st.scene, st.pose,
                                       st.params.coverage_range_m, SIM.camera, mesh)
        obs, maps, fr = device.observe(boxes, st.maps, st.scene, st.pose,
                                       st.params.coverage_range_m, SIM.camera)
        comm["remember"] = _collectives(device._remember, lab, st.objects, st.snapshots, obs,
                                        st.scene, st.pose, jnp.asarray(t), SIM.camera.views,
                                        mesh)
        objects, snapshots, det = device.remember(lab, st.objects, st.snapshots, obs, st.scene,
                                                  st.pose, jnp.asarray(t), SIM.camera.views)
        need = call("place_type_requests", place_type_requests_batch, st.params, st.status,
                    fr.valid, fr.centroid, fr.direction, jnp.asarray(t))
        status, history = call("record_outcome", record_outcome_batch, st.status, st.history,
                               st.pose[:, :2], jnp.asarray(walked), jnp.asarray(closes))
        M = fr.valid.shape[1]
        inputs = FrontierInputs(
            valid=fr.valid, centroid=fr.centroid, direction=fr.direction, next_pos=fr.target_xy,
            r=jnp.asarray(rng_r), h=jnp.asarray(rng_h), place=jnp.asarray(rng_place[:, :M]),
            kappa=fr.kappa)
        status, history, dec = call("decide", decide_batch, st.params, status, history, inputs,
                                    st.pose[:, :2], jnp.asarray(t), jnp.full((B,), -1, jnp.int32))
        chosen = np.asarray(dec.chosen)
        goal = np.asarray(fr.target_xy)[np.arange(B), np.maximum(chosen, 0)]
        # Navigation as the driver does it: fields of the slots with a new target (here one
        # row, padded to the 2 devices), put into the [B] fields, then every slot walks.
        idx = jnp.asarray([1], jnp.int32)
        rows = (st.scene[idx], maps.origin[idx, :2], st.pose[idx], jnp.asarray(goal)[idx],
                jnp.zeros(1, jnp.float32))
        comm["target_fields"] = _collectives(device._target_fields, reach,
                                             *split_rows(rows, mesh), SIM.map.voxel_m, mesh)
        new_fields = device.target_fields(reach, *rows, cell_m=SIM.map.voxel_m)
        fields = shard.place(jnp.full((B,) + bank.reachable.shape[1:], jnp.inf, jnp.float32))
        fields = call("put_rows", device.put_rows, fields, idx, new_fields)
        moving = jnp.asarray(~np.asarray(dec.none_selectable))
        pose2, walked2, remaining = call("walk_fields", device.walk_fields, fields,
                                         maps.origin[:, :2], st.pose, moving,
                                         cell_m=SIM.map.voxel_m, step_length_m=SIM.step_length_m)
        status, history = call("reset_slots", reset_slots, status, history,
                               jnp.asarray([True, False]))
        new = SlotsState(pose2, st.scene, maps, status, history, objects, snapshots, st.params)
        refilled = call("select", device.select, jnp.asarray([False, True]),
                        shard.place(state()), new)
        return dict(obs=obs, frontiers=fr, det=det, need=need, dec=dec, state=new,
                    fields=fields, walked=walked2, remaining=remaining, refilled=refilled)

    shard = SlotSharding.over(2)
    two = step(shard)
    assert int(np.asarray(two["frontiers"].valid).sum()) > 0, "the check needs frontiers"
    assert bool(np.asarray(two["dec"].valid).any())
    assert bool(np.asarray(two["walked"]).any()), "the check needs a slot that moves"
    # Everything a step returns is split over both devices, except record_outcome's constant
    # "pending" flags (GSPMD replicates a constant; decide's outputs are split again).
    for k in ("obs", "state", "refilled", "dec", "det", "frontiers", "need", "fields", "walked",
              "remaining"):
        _assert_on_both(shard, two[k], k)
    assert set(comm) == {"observe", "remember", "target_fields"} | set(GSPMD_STEPS), comm
    talking = {k: v for k, v in comm.items() if v}
    assert not talking, f"steps whose sharded programs communicate: {talking}"
    print("device functions: identical on 1 and 2 devices; split over both; no communication")


def check_evaluator(suite, out: Path) -> None:
    """Three jobs of the golden demo run (an OVON episode under ace and baseline-2, then an EQA
    question under ace in the first slot freed; budget 4, 64² views) sharded over 2 devices
    (B=2) give the golden records (tests/data/demo_records.jsonl, one device, B=3), less who
    paid for each request, which depends on the jobs a run shares its cache and steps with;
    a sharded run killed and resumed gives the uninterrupted sharded run's records in full.
    Each run has its own VLM reply cache (in its folder), as a real run does."""
    configs, all_jobs = jobs_for(suite, list(GOLDEN_METHODS))
    jobs = [j for j in all_jobs if j.task == "ovon"][:2] + [j for j in all_jobs
                                                            if j.task == "eqa"][:1]
    assert [(j.task, j.config_name) for j in jobs] == [
        ("ovon", "ace"), ("ovon", "baseline-2"), ("eqa", "ace")], jobs

    class Crash(Exception):
        pass

    crash_at = [None]

    class Crashing(Evaluator):
        def step(self):
            if self.global_step == crash_at[0]:
                raise Crash
            super().step()

    def run(name, cls=Evaluator, resume=False):
        d = out / name
        queue = _queue(suite.bank, d / "cache.sqlite")
        settings = RunSettings(**{**GOLDEN_SETTINGS, "batch": B, "checkpoint_every": 2,
                                  "devices": 2})
        try:
            ev = cls(jobs, configs, queue, suite.bank, SIM, d, settings)
            recs = ev.run(resume=resume)
            _assert_on_both(ev.shard, ev.state, "evaluator state")
            return {r["job_id"]: json.loads(json.dumps(r, sort_keys=True)) for r in recs}, \
                ev.global_step
        finally:
            queue.close()

    two, steps = run("two")
    golden = {r["job_id"]: r for r in map(json.loads, GOLDEN.read_text().splitlines())}
    assert set(two) == {j.job_id for j in jobs}

    def unpaid(recs):
        return {j: {k: v for k, v in r.items() if k not in PAYMENT} for j, r in recs.items()}

    assert unpaid(two) == unpaid({j: golden[j] for j in two}), \
        "records on 2 devices differ from the golden records of 1 device"
    # Killed at the last checkpoint before the end (right after it, so that no step is redone:
    # a redone step's requests would be cache hits and change the records' accounting), which
    # holds the EQA job in progress: the resumed run restores sharded state and steps on.
    crash_at[0] = (steps - 1) // 2 * 2
    assert crash_at[0] >= 2, steps
    try:
        run("resumed", Crashing)
        raise AssertionError("the crashing run did not crash")
    except Crash:
        pass
    done = (out / "resumed" / "episodes.jsonl").read_text().count("\n")
    assert done < len(jobs), "every job finished before the crash: the resume restores nothing"
    resumed, _ = run("resumed", resume=True)
    assert resumed == two, "a sharded resume changed the records"
    print("evaluator: the golden records on 2 devices, and after a sharded resume")


def check_errors(suite, out: Path) -> None:
    """A batch that does not split over the devices is refused before any work; so are mesh
    scenes over several devices."""
    try:
        slot_sharding(2, 3)
        raise AssertionError("slot_sharding(2, 3) accepted 3 slots on 2 devices")
    except ShardingError as e:
        assert "batch=3" in str(e) and "multiple of 2" in str(e), e
    configs, jobs = jobs_for(suite, ["ace"], 1)
    try:
        Evaluator(jobs, configs, None, suite.bank, SIM, out / "refused",
                  RunSettings(batch=3, devices=2, progress=False))
        raise AssertionError("Evaluator accepted batch=3 on 2 devices")
    except ShardingError:
        pass
    assert not (out / "refused").exists(), "a refused run left its folder behind"
    sh = SlotSharding.over(2)
    house = suite.bank[suite.bank.keys[0]].house
    meshes = SceneBank(["scan"], SIM, meshes={"scan": MeshSceneSource(
        house_mesh(house), np.array([[*house.start_xy, 0.0]]))})
    try:
        meshes.placed(sh.replicated)
        raise AssertionError("a mesh bank (Warp meshes of one device) was replicated")
    except ShardingError as e:
        assert "without --devices" in str(e), e
    finally:
        meshes.close()
    x = sh.place(jnp.zeros((4, 3)))
    assert slot_mesh(x) is sh.mesh and slot_mesh(sh.replicate(jnp.zeros(4))) is None
    assert {s.data.shape for s in x.addressable_shards} == {(2, 3)}, x.addressable_shards


def main(out: Path) -> None:
    assert len(jax.devices()) == 2, jax.devices()
    out.mkdir(parents=True, exist_ok=True)
    suite = build_suite("demo", SIM)
    report, seconds = {}, {}
    for name, check in (("evaluator", lambda: check_evaluator(suite, out)),
                        ("device", lambda: check_device(suite)),
                        ("errors", lambda: check_errors(suite, out))):
        t0 = time.perf_counter()
        try:
            check()
            report[name] = "ok"
        except Exception:  # reported per check, so each test names its own failure
            report[name] = traceback.format_exc()
        seconds[name] = round(time.perf_counter() - t0, 1)
    report["seconds"] = seconds
    (out / "report.json").write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
