"""SlotSharding: the slot axis of a run's device state split over the local devices of one host.

A 1-D device ``Mesh`` with one axis, ``"slots"``. Every leaf of the slot state (leading axis B)
is placed with ``NamedSharding(mesh, P("slots"))`` — B/n consecutive slots per device — and the
data all slots share (the scene bank's boxes and navigable grids, the detector's labels) is
replicated on every device. The device steps stay the same jit-compiled, vmap-ped functions;
given sharded inputs, each device computes its own slots and the outputs keep the slot
sharding, so the state stays spread over the devices from one step to the next instead of being
gathered.

Two ways get there. The decision steps (acejax.policy.decision) are plain ``jit`` of a ``vmap``:
GSPMD partitions them over the sharded axis and compiles no cross-device op. GSPMD alone is not
enough for the perception steps: the box renderer's ``lax.map`` over chunks of the flattened
B·V views (a loop that indexes the sharded axis) and its compaction of overflowing tiles across
all views, and the detector's batched ``top_k``, make XLA all-gather their operands and render
the whole batch on every device. ``observe`` and ``remember`` (acejax.run.device) therefore
run their body under :func:`per_slot` (``jax.shard_map``): each device runs the unchanged
single-device code on its own B/n slots with no communication, and loops stop when the
device's own slots are done. So does ``target_fields``, whose n rows (the slots with a new
navigation target) come gathered from the slots and would otherwise be computed whole, and
redundantly, by every device: :func:`split_rows` pads and splits them. The steps find the mesh
from their arguments (:func:`slot_mesh`, :func:`mesh_of`), so callers pass placed arrays and
nothing else.

Arrays made on the host each step (numpy → ``jnp.asarray``) are uncommitted; jit moves them to
the sharding it needs, so host code does not have to know about the mesh.

``SlotSharding.none()`` is the default of a run: no mesh, every method returns its input, and the
run behaves exactly as without this module (one default device).
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

SLOTS = "slots"  # the mesh axis the slot axis is split over


class ShardingError(ValueError):
    """A device count or batch that cannot be sharded; the message names the setting."""


def _local_devices(devices) -> list:
    """``devices`` as a list of local devices: None → all, an int n → the first n, or a
    sequence of devices as given."""
    local = jax.local_devices()
    if devices is None:
        return list(local)
    if isinstance(devices, (int, np.integer)) and not isinstance(devices, bool):
        n = int(devices)
        if n < 1:
            raise ShardingError(f"devices={n}: must be >= 1")
        if n > len(local):
            raise ShardingError(f"devices={n}: this host has only {len(local)} local "
                                f"{local[0].platform} device(s)")
        return list(local[:n])
    out = list(devices)
    if not out:
        raise ShardingError("devices: an empty list of devices")
    return out


class SlotSharding:
    """Placement of slot state (leaves [B, ...]) and shared data on a 1-D mesh over devices.

    Build with :meth:`over` (a device count or list) or :meth:`none` (no mesh: every method is
    the identity). ``slots``: NamedSharding(mesh, P("slots")); ``replicated``: NamedSharding
    (mesh, P()).
    """

    def __init__(self, mesh: Mesh | None):
        self.mesh = mesh
        if mesh is None:
            self.slots = self.replicated = None
        else:
            self.slots = NamedSharding(mesh, PartitionSpec(SLOTS))
            self.replicated = NamedSharding(mesh, PartitionSpec())

    @classmethod
    def over(cls, devices: int | Sequence | None = None) -> "SlotSharding":
        """A mesh over ``devices``: None = all local devices, an int n = the first n local
        devices, or a sequence of devices."""
        return cls(Mesh(np.asarray(_local_devices(devices), dtype=object), (SLOTS,)))

    @classmethod
    def none(cls) -> "SlotSharding":
        """No mesh: state stays where JAX puts it by default (one device)."""
        return cls(None)

    @property
    def active(self) -> bool:
        return self.mesh is not None

    @property
    def n_devices(self) -> int:
        return 1 if self.mesh is None else int(self.mesh.devices.size)

    def __repr__(self) -> str:
        if self.mesh is None:
            return "SlotSharding.none()"
        return f"SlotSharding({self.n_devices} x {self.mesh.devices.flat[0].platform})"

    def check_batch(self, batch: int) -> None:
        """ShardingError unless ``batch`` slots split evenly over the devices."""
        check_split(self.n_devices, batch)

    def place(self, state):
        """``state`` (a pytree whose leaves all have the same leading slot axis B) with every
        leaf sharded on that axis. A leaf that is already so placed is not copied."""
        if self.mesh is None:
            return state
        leaves = jax.tree_util.tree_leaves_with_path(state)
        sizes = {np.shape(x)[0] if np.ndim(x) else None for _, x in leaves}
        if len(sizes) != 1 or None in sizes:
            bad = [(jax.tree_util.keystr(p), np.shape(x)) for p, x in leaves]
            raise ShardingError(f"place: every leaf needs the same leading slot axis; got {bad}")
        (batch,) = sizes
        self.check_batch(batch)
        return jax.device_put(state, self.slots)

    def replicate(self, tree):
        """``tree`` (a pytree of arrays) with a full copy on every device."""
        if self.mesh is None:
            return tree
        return jax.device_put(tree, self.replicated)

    def unsharded(self, tree) -> list[str]:
        """Key paths of the leaves of ``tree`` (a slot pytree) that are *not* split on the slot
        axis over this mesh, e.g. because a step gathered them; [] when all are. Empty leaves
        (an image batch rendered without colour) hold nothing to split and are not listed."""
        if self.mesh is None:
            return []
        out = []
        for path, x in jax.tree_util.tree_leaves_with_path(tree):
            if getattr(x, "size", 1) == 0:
                continue
            sh = getattr(x, "sharding", None)
            if sh is None or not sh.is_equivalent_to(self.slots, x.ndim):
                out.append(jax.tree_util.keystr(path))
        return out


def check_split(devices: int, batch: int) -> None:
    """ShardingError unless ``devices`` >= 1 and ``batch`` slots split evenly over them (the
    local devices are not looked at: for a host that plans work other hosts run)."""
    if devices < 1:
        raise ShardingError(f"devices={devices}: must be >= 1")
    if batch % devices:
        raise ShardingError(f"batch={batch}: the slots must split evenly over {devices} devices "
                            f"(use a multiple of {devices})")


def slot_sharding(devices: int | None, batch: int) -> SlotSharding:
    """The sharding of a run of ``batch`` slots: ``devices`` None → :meth:`SlotSharding.none`
    (today's single default device), else a mesh over the first ``devices`` local devices;
    ShardingError when ``batch`` does not split evenly over them or the host lacks them."""
    if devices is None:
        return SlotSharding.none()
    check_split(devices, batch)
    return SlotSharding.over(devices)


def mesh_of(x) -> Mesh | None:
    """The slot mesh ``x`` is placed on (split or replicated), when it has several devices;
    None otherwise (one device, uncommitted, a tracer inside jit, another mesh)."""
    sh = getattr(x, "sharding", None)  # tracers have none (AttributeError → None)
    if not isinstance(sh, NamedSharding) or sh.mesh.size < 2 or SLOTS not in sh.mesh.axis_names:
        return None
    return sh.mesh


def slot_mesh(x) -> Mesh | None:
    """The mesh ``x`` (an array with a leading slot axis) is split over, when it is split on
    the ``"slots"`` axis of a mesh of several devices; None otherwise (one device,
    uncommitted, replicated, or another layout), in which case plain jit applies."""
    mesh = mesh_of(x)
    spec = tuple(x.sharding.spec) if mesh is not None else ()
    return mesh if spec and spec[0] == SLOTS else None


def split_rows(tree, mesh: Mesh):
    """``tree`` (leaves with a common leading axis n) padded to a multiple of ``mesh``'s
    devices by repeating its last row, and split over them; slice results back to ``[:n]``."""
    n = jax.tree_util.tree_leaves(tree)[0].shape[0]
    pad = -n % mesh.size

    def grow(a):
        a = jnp.asarray(a)
        return jnp.concatenate([a, jnp.repeat(a[-1:], pad, 0)]) if pad else a

    return jax.device_put(jax.tree_util.tree_map(grow, tree),
                          NamedSharding(mesh, PartitionSpec(SLOTS)))


def per_slot(body, mesh: Mesh | None, shared: tuple[int, ...] = ()):
    """``body`` (positional arguments; outputs all with a leading slot axis) run on each
    device's own slots of ``mesh``: arguments numbered in ``shared`` are replicated (whole on
    every device), the others split on their leading axis. ``mesh`` None: ``body`` itself.
    Call it inside ``jit`` with ``mesh`` a static argument."""
    if mesh is None:
        return body

    def run(*args):
        specs = tuple(PartitionSpec() if i in shared else PartitionSpec(SLOTS)
                      for i in range(len(args)))
        # check_vma off: the body is single-device code with no collectives, whose loops start
        # from constants (replicated) and carry slot data (varying), which the check rejects.
        return jax.shard_map(body, mesh=mesh, in_specs=specs, out_specs=PartitionSpec(SLOTS),
                             check_vma=False)(*args)

    return run
