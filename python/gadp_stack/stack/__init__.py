"""The running stack: one OS process per node over Zenoh, started and supervised from a YAML
launch profile (`gadp run configs/profiles/sim.yaml`)."""
