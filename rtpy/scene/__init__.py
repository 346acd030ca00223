"""The scene graph: plain Python objects built by the Lua `gr` calls."""
