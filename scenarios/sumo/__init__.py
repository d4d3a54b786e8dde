"""SUMO: networks built from plain XML, lane-level routes, libsumo traffic."""
