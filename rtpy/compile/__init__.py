"""Scene graph → World: flattening, packing, features."""
