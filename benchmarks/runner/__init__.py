"""How cells are run: the entries (learners, controls, references), one job lifecycle (claim, train,
evaluate, commit, release), executors (process pool, Ray), the suite driver, report steps, and the
budget curves with their cost model."""
