"""trajopt: free-floating space-robot trajectory planning (model, Bézier curves, rollout)."""
