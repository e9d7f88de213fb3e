# An axis-aligned box of configuration space: lower[i] <= x[i] <= upper[i] for every sensor i.
# Infinite bounds (-.inf and .inf in YAML) are allowed: regions at the edge of the data extend to
# infinity.
float64[] lower
float64[] upper
