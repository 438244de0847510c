"""Hardware abstraction: the interface the modules see (``base``) and its hardware backends."""
