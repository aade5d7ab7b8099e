"""Resource-adaptive search for objects from probabilistic hints (book §6.4.3, Figs 6.12-6.15).

A search task ("look for the red letter, I need it in ten minutes; it is probably next to
Michael's desk in A-120 or in A-111") becomes a grid distribution over where the item may lie
(`hints`), the robot's chances of seeing each grid cell from each viewpoint with each look of
its pan-tilt camera (`viewpoints`), travel times between viewpoints on the planner's occupancy
grid (`travel`), and a search plan that minimises the expected time to find the item or, given a
deadline, maximises the probability of finding it in time (`planner`). Plain classes: no zenoh,
so that a plan adaptor, the projector and the unit tests call them directly.
"""
