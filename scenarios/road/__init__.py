"""Road geometry: the route's centre line, corner rounding, the catalogue's parametric shapes."""
