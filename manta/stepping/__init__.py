"""Stepping a tick: the step rules written once (`rules.StepEngine`: latching, sample-and-hold,
noise, finite checks, over any executor of `manta.runtime`), the rate windows (`rates`), the
noise block (`noise`), and the views over them: `sim.Sim`, `batch.BatchSim` and
`trajectory.Trajectory`."""
