"""Checkpoints of a run: the device state pytree and the host state (JSON) in one orbax step.

Saved every N decision steps; a resumed run restores the latest complete step (orbax writes a
step to a temporary directory and renames it when complete, so a kill mid-save leaves the
previous step intact).
"""

from __future__ import annotations

from pathlib import Path

import orbax.checkpoint as ocp


class Checkpoints:
    def __init__(self, directory, keep: int = 2):
        self.directory = Path(directory).absolute()
        self._mgr = ocp.CheckpointManager(
            self.directory,
            options=ocp.CheckpointManagerOptions(max_to_keep=keep,
                                                 enable_async_checkpointing=False))

    def latest_step(self) -> int | None:
        return self._mgr.latest_step()

    def save(self, step: int, device_state, host_state: dict) -> None:
        self._mgr.save(step, args=ocp.args.Composite(
            device=ocp.args.StandardSave(device_state), host=ocp.args.JsonSave(host_state)))
        self._mgr.wait_until_finished()

    def restore(self, like_device_state, step: int | None = None):
        """(device_state, host_state) of ``step`` (default: the latest). ``like_device_state``
        gives the pytree structure, shapes and dtypes to restore into."""
        step = self.latest_step() if step is None else step
        if step is None:
            raise FileNotFoundError(f"{self.directory}: no checkpoint to resume from")
        out = self._mgr.restore(step, args=ocp.args.Composite(
            device=ocp.args.StandardRestore(like_device_state), host=ocp.args.JsonRestore()))
        return out["device"], out["host"]

    def close(self) -> None:
        self._mgr.close()
