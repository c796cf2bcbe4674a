"""Plans from a model, as records and files: `generate` (greedy, sampled, constrained, best of N,
programmes, lock and complete), several draws per boundary (`draws`) and files of generated
plans (`outfile`). Builds on `decoding` and the layers below it."""
