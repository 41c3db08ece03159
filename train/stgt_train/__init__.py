"""stgt_train: the PyTorch trainer of the STGT (docs/DESIGN.md §2). Same configs, corpus and
checkpoint directory as `host-tools train`; one process or many with torchrun."""
