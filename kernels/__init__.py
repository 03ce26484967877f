"""Warp kernels exposed to JAX through warp.jax_experimental.jax_kernel."""
