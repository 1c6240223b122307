# The clean world: nothing added to the simulation (the paper's protocol; the default).
# Images are byte-identical to the plain renderer's. See docs/world.md and messy.yaml.
name: clean
