"""What a user runs, over everything below: the command line (`cli`, with `guard`, its one
error path), the notebook studio (`studio`), `design` on a drawing, the demo, the paper's
experiments (`reproduce`, `experiment`) and the notebooks' helpers (`explain`, `explore`,
`samples`, `outlines`)."""
