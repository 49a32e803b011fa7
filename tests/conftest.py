"""Test session set-up: two XLA CPU devices (so sharded code runs on a 2-core CI machine
as it would on many devices) and float64 enabled; float32 paths are tested by passing
float32 arrays explicitly."""

import jax

jax.config.update("jax_num_cpu_devices", 2)
jax.config.update("jax_enable_x64", True)
