"""The decoder's rules, one module per family; each reads the state and returns masks."""
