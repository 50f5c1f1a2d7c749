"""Tracing: every part's update(ctx) traced into one symbolic graph, the tick.

`tracing` collects the world's parts and evaluates their updates into a `TickSpec`, `context`
holds the `TickContext` a part's update receives, `layout` names the slots of the tick's vectors,
and `tick` builds the `Tick` (the pure step function) from a world.
"""
