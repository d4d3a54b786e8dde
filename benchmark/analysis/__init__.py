"""Statistics over seeds: entry figures, aggregates, learning curves, leaderboard, plots."""
