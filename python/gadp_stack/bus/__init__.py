"""The Zenoh bus of the running stack: key expressions, the versioned message schema, sessions."""
