"""The GPT-2 and how it learns: the model and its checkpoints (`model`), the ergonomic loss
(`loss`), batches (`data`) with augmentation (`augment`), and the training loop (`train`)."""
