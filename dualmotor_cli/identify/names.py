"""The identification experiments by name, importable without numpy (the CLI lists them)."""

#: The experiments in the order ``identify all`` runs them (friction before dynamic, which feeds it forward).
EXPERIMENTS = ("backlash", "friction", "static-friction", "dynamic", "top-speed", "presliding")
