"""Table 1 and the tables beside it, from plans: the paper's metrics (`metrics`), realism
(`realism`, `fid`), diversity (`diversity`) and the README's results block (`results`)."""
