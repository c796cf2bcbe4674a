"""What a plan means for the people in it, read off the plan: the paper's ergonomic cost
(`ergonomics`), access and circulation (`livability`), interior doors (`doors`), plausible room
counts and sizes (`plausible`), room programmes (`programme`) and the qualitative criteria of
the paper's figures (`criteria`). Imports only `core`."""
