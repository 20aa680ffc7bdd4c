"""The `certgrasp` command line: one module per verb, discovered at start-up."""
