"""Shared by the closed-loop tests: fly a mission loop to its end."""


def run_to_end(loop):
    """Start ``loop`` and step it to the end, re-planning on every trigger but the last
    step's (nothing is left to plan for). Returns the loop for its state and histories."""
    loop.start()
    while not loop.done:
        trigger = loop.step()
        if trigger and not loop.done:
            loop.replan(trigger)
    return loop
