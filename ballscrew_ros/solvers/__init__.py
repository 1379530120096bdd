"""Static equilibrium, the Newmark–Newton reference integrator and the compiled fast path."""
