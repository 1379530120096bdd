# SPDX-License-Identifier: Apache-2.0
"""Static equilibrium, the Newmark–Newton reference integrator and the compiled fast path."""
