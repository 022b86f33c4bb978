/*
 * sweep.h - `flexrig sweep`: the experiment once per value of the swept
 * keys, each run a `flexrig run` child, then one page over the sweep.
 */
#ifndef FLEXRIG_SWEEP_H
#define FLEXRIG_SWEEP_H

/*
 * cmd_sweep - the whole command: @argv as after its name (argv[0] is
 * "sweep").  Context: init (a whole program).  Return: the exit code.
 */
int cmd_sweep(int argc, char **argv);

#endif
