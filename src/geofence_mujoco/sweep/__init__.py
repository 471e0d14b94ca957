"""Monte Carlo sweeps: many scenarios from one file, run in parallel, summarised per group.

``geofence-mujoco sweep SWEEP.yaml`` reads a sweep file, builds and validates every run's
scenario before any run starts (:mod:`.plan`), runs them in worker processes, on a Dask
cluster, or (kinematic sweeps) vectorised in chunks by :mod:`geofence_mujoco.sweep.batch`
(:mod:`.executors`), saves one row per run in batches under
``runs/sweeps/<name>/`` so an interrupted sweep resumes (:mod:`.store`), and writes a
report with Wilson intervals and plots (:mod:`.report`, :mod:`.plots`).

Sweep file, version 1 (every key but ``base`` optional)::

    version: 1
    name: evidence              # output folder runs/sweeps/<name>/ (default: file stem)
    base: ../scenarios/khepera_experiment.yaml    # base scenario, relative to this file
    seed: 20240601              # root of every random draw (integer >= 0, default 0)
    samples: 1000               # random draws per grid cell (default 1)
    paired: true                # sample j of every cell gets the same draws (default true)
    set:                        # fixed overrides, dotted scenario keys
      duration: 30.0
    grid:                       # cartesian product, last axis varying fastest
      robot.saturation: [clip, scale, turn_priority]     # a key and its values
      robot.speed: {from: 0.2, to: 0.5, step: 0.1}       # a range, both ends included
      controller.kappa: {from: 0.01, to: 0.05, num: 5}
      noise:                                             # a named axis: label -> overrides
        none: {sensors.position_noise_std: 0.0, sensors.heading_noise_std_deg: 0.0}
        2mm_0.5deg: {sensors.position_noise_std: 0.002, sensors.heading_noise_std_deg: 0.5}
    random:                     # drawn per run
      sensors.seed: {integers: [0, 1000000000]}          # both ends included
      controller.kappa: {uniform: [0.01, 0.05]}          # lo <= x < hi
      geometry.orbit.direction: {choice: [ccw, cw]}
    start:                      # start poses (default: the base scenario's)
      position: {region: disc, margin: 0.0}              # or {region: annulus, inner: , outer: }
      heading: feasible                                  # or uniform, fixed
      redraw: 100                                        # see geofence_mujoco.sweep.starts
    groups:                     # report tables (default: one table by every grid axis)
      - [noise]
      - [robot.saturation, noise]

Every run gets ``video.enabled: false``. A run's draws depend only on the seed and its
index (:mod:`.plan`), so rows are identical whatever the worker count or executor.
"""
