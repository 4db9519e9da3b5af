"""`rotcal simulate`: a program run many times, unchanged, each time on a virtual machine
drawn afresh, and the spread of its reported values against each trial's truth (ISO/TS
15530-4). docs/simulate.md describes the `[simulate]` table, the statistics and the files.

- `draws`: one trial's scene, from the scene's `[simulate]` table and the trial's seed;
- `truths`: which reported value is compared with which truth (data, not code);
- `trials`: one trial, seed to result, through the function `rotcal run` uses;
- `store`: the trials' SQLite file, written as each trial finishes; resuming reads it;
- `stats`: bias, standard uncertainty, coverage interval and sensitivities per value;
- `pool`: where the trials run: local worker processes, or a Dask cluster;
- `page`: the report page.

The harness reads the virtual machine's truth (to compare); the program never does.
"""
