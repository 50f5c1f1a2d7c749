"""Stepping a tick: the step rules written once (`rules.Runtime`: latching, sample-and-hold,
noise, finite checks), the rate windows (`rates`), the noise block (`noise`), and the views over
them: `sim.Sim`, `batch.BatchSim` and `trajectory.Trajectory`."""
