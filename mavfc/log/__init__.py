"""Flight logs: the ULog format (:mod:`ulog`), the bus-to-ULog topic table (:mod:`topics`), the
off-the-fast-path file writer (:mod:`writer`) and the on-disk log store (:mod:`store`)."""
