"""What an experiment is and where it lives: the config and its profiles, suites of worlds and entries,
world versions, evaluation spawns, the results store and the shared encoders' records. Plain data and
storage; nothing here trains, analyses or imports the rest of the harness."""
