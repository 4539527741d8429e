/* gaitsim.h: the whole public API of libgaitsim in one include (each header under
 * gaitsim/ also stands alone). Build against an installed gaitsim with
 *   cc prog.c $(pkg-config --cflags --libs gaitsim)
 * examples/embed.c is a short program to start from. tests/test_headers.sh checks that
 * this file includes every public header. */
#ifndef GAITSIM_H
#define GAITSIM_H

#include "gaitsim/atomic_file.h"
#include "gaitsim/checkpoint.h"
#include "gaitsim/datadir.h"
#include "gaitsim/dist.h"
#include "gaitsim/env.h"
#include "gaitsim/eval.h"
#include "gaitsim/gym.h"
#include "gaitsim/json.h"
#include "gaitsim/kinematics.h"
#include "gaitsim/measures.h"
#include "gaitsim/millard.h"
#include "gaitsim/model.h"
#include "gaitsim/msk.h"
#include "gaitsim/muscle.h"
#include "gaitsim/nn.h"
#include "gaitsim/policy.h"
#include "gaitsim/ppo.h"
#include "gaitsim/reference.h"
#include "gaitsim/rng.h"
#include "gaitsim/sim.h"
#include "gaitsim/stats.h"
#include "gaitsim/stiffness.h"
#include "gaitsim/storage.h"
#include "gaitsim/stream.h"
#include "gaitsim/stream_msg.h"
#include "gaitsim/stream_sim.h"
#include "gaitsim/svg.h"
#include "gaitsim/task_gait.h"
#include "gaitsim/term.h"
#include "gaitsim/terrain.h"
#include "gaitsim/text.h"
#include "gaitsim/threadpool.h"
#include "gaitsim/train.h"

#endif
