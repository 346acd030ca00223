"""The wavefront renderer: ray records, stages, the loop, film, statistics."""
