"""What a run is asked to do: the reference trajectories (:mod:`.trajectories`), the contexts of
contextual tuning (:mod:`.contexts`) and the plant scenarios of robust tuning (:mod:`.scenarios`)."""
