/*
 * sim/sim_config.h - the simulator's core configuration (SR_CONFIG hook):
 * a PC has room for much larger scenes than a board, so the simulator
 * raises the object limits of firmware/core/sr_config.h. The host compiler
 * accepts scenes up to these limits and says when one is over a board's
 * defaults (host/scanray/scene.py mirrors both sets; a test checks them).
 */
#ifndef SIM_CONFIG_H
#define SIM_CONFIG_H

#define SR_MAX_LIGHTS 32
#define SR_MAX_MATERIALS 1024
#define SR_MAX_SPHERES 1024
#define SR_MAX_PLANES 64
#define SR_MAX_TRIANGLES 4096
#define SR_MAX_BOXES 1024
#define SR_MAX_CYLINDERS 1024
#define SR_MAX_CSG_NODES 256
#define SR_MAX_CSG_LEAVES 16
#define SR_MAX_MESHES 64
/* the virtual board's (scanray-sim --serve) scene capacity: a PC holds
 * the two blob buffers of a large mesh easily */
#ifndef SR_APP_SCENE_CAPACITY /* (a -D wins: the link fuzzer sets its own) */
#define SR_APP_SCENE_CAPACITY (4ul * 1024ul * 1024ul)
#endif

#endif
