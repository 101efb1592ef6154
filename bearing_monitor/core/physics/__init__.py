"""Physics: bearing geometry, Hertz contacts, load distribution, defects, the rotor models and
the simulator (the paper in ../shared/reference/paper.md; docs/physics.md)."""
