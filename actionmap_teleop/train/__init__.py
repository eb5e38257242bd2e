"""All of training an action map (METHOD.md §2–4); builds on maps/ (what a map is).

settings.py       `TrainSettings`: one run's settings, every check in one place; LOOPS
loop.py           `train_map`: the training loop, the reference step (the definition) and
                  the fast loop; its docstring says which objective each step implements
fused.py          `FusedStep`: the hand-written forward/backward + fused Adam
native.py         SCN's step and Adam in C++ (native_scn.cpp), built on first use
data_parallel.py  each mini-batch of the fast loop split over processes
autotune.py       which of those paths trains on this CPU (a rule from the measured figures)
sources.py        the --data sources: RoboTasks9, bags, scripted demos, .npz
pipeline.py       `train_to_file`: data -> checked tuples -> model file + report + plot
"""
