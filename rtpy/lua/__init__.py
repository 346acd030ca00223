"""The sandboxed Lua runtime that runs scene scripts and builds the scene graph."""
