"""The evidence, apart from the product: evaluation of a policy in the emulator (the spec, the
workers, the matrix, the reports and the results page), the benches, the soak, the re-creation
of the reference's IPOPT projection, plots and the demo. Nothing in the product imports it."""
