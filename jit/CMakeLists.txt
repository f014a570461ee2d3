# jit: added by its issue
