"""The world and the search.

Everything a motion planner needs and nothing it learns: the road frame, the one
kinematic bicycle model, traffic scenes, the collision test, the primitive
plug-in interface, and the heuristic-guided RRT over primitives. This package
imports nothing else of skillplan, so a planner user never pulls in torch.
"""
