seed=7
