"""Layer 1, the foundation: errors, schemas, units, bundled-data access, the service calendar
and atomic file writing. It imports nothing else of netsim, power or optimise (a test guards
this), so every other layer can build on it."""
