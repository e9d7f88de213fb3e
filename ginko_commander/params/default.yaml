# GINKO's parameters, one section per node (ROS 2 params-file format): the `default` profile,
# the paper's system with our additions (paper.yaml is the paper's as written; see
# docs/paper-profile.md for which key is whose). scripts/ginko up --params FILE takes a file
# like this one (--profile NAME a shipped one); every key is a declared parameter.
ginko_sim:
  ros__parameters:
    world: default          # a world name (default, noisy, ranges, diffdrive) or a path to a world YAML
    mode: lockstep          # lockstep or realtime
    seed: 0
ginko_learner:
  ros__parameters:
    repartitioning: incremental   # complete | incremental
    consistency: active           # active | passive
    boundary: conservative        # conservative | liberal
    passive_interval: 100
    dead_band: -1.0               # -1: each sensor's noise band found from its data; >= 0 sets it
    significance: bonferroni      # bonferroni (ours) | fixed (the paper: t_alpha as given)
    t_alpha: 1.0                  # the fixed confidence factor (with significance: fixed)
    split_ranking: null_error     # null_error (ours) | dissimilarity (the paper's d)
    max_abs_value: 1.0e+06        # larger sensor values are refused (ginko_learner/README.md)
    max_change: 1.0e+04           # larger changes in one step are refused
    publish_period: 0.1
ginko_planner:
  ros__parameters:
    max_depth: 24
    cost: steps                   # steps (fewest plan steps; ours) | expected_steps (ours)
    oqb: sweep                    # sweep (ours) | contact | paper
    optimistic: true              # ours; false: plan on the model only (the paper)
    clearance: false              # ours when true: plans keep a few steps from obstructions
    probe_share: 0.5              # ours; 0: exploration is the paper's random wander
    novelty: 1.0                  # ours; 0: uniform random actions
    follow_obstacles: true        # ours; false: a stalled step replans at once
    max_hold: 15                  # longest exploration hold, steps
ginko_monitor:
  ros__parameters: {}
