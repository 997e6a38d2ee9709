"""Velocity-field analysis (the paper's Fig. 2): does v_theta point at the held-out expert action or at
the nearest training action? `velocity_field` is the pure computation, `cli` the `djfm-analyze` command.
Solver tuning: `autotune` (pure) chooses jump_t and N from the field's Jacobian-norm profile and held-out
action errors, `tune_cli` is the `djfm-tune` command. `heldout` holds what the commands share: the
dataset's frames, the held-out split and the checkpoint's normalised space."""
