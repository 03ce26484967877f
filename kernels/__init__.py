"""Warp kernels exposed to JAX through warp.jax_experimental.jax_kernel (and host-side
queries). Importing this package initialises Warp quietly (:mod:`kernels.warp_init`), so every
kernel module here, the only code of acejax that launches Warp, starts from a silent runtime."""

from kernels.warp_init import init_warp

init_warp()
