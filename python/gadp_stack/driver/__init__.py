"""The robot side of the bus as a contract (docs/driver.md): `contract.py` holds the clauses,
`probe.py` plays the controller's and the supervisor's side against one driver process,
`check.py` runs the clauses (`gadp driver check`), `python -m gadp_stack.driver` runs a driver."""
