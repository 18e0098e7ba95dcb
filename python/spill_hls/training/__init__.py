"""Training of the controllers through the differentiable spill model, evaluation, experiments.

grid (PID by grid search), pid_gd (PID by gradient descent on the paper's composite loss),
supervised (GRU+SL, TCN+SL), evaluate (SDF on the evaluation set), experiments (tables 1-3,
figures 1-2). Every closed-loop run goes through spill_hls.loop.run_loop.
"""
