/* cvode_block.h (internal to the library): SUNDIALS pieces for a system of independent
 * 2-state blocks, y = (x_0, x_1) per block, as gaitsim's muscles are:
 *   - a block-diagonal SUNMatrix (one 2x2 block per muscle, row major),
 *   - a direct SUNLinearSolver that inverts each block,
 *   - compiled vector operations for the serial N_Vector that CVODE calls at every step,
 *     including an error norm that is the largest WRMS norm of one block.
 * Why: Debian's SUNDIALS 6.4 libraries are built without optimisation (their vector and
 * band-matrix loops keep every index in memory), and for 184 states CVODE's vector work
 * costs more than the muscle equations. These are the SUNDIALS extension points for user
 * matrices, solvers and vector operations (SUNDIALS 6.4 user guide, "Description of the
 * SUNMatrix/SUNLinearSolver/NVECTOR modules"). */
#ifndef GS_CVODE_BLOCK_H
#define GS_CVODE_BLOCK_H

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>

/* Block-diagonal matrix of nblocks 2x2 blocks; NULL when out of memory. */
SUNMatrix gsi_cvb_matrix_create(int nblocks, SUNContext ctx);

/* The 4 entries (row major) of block k of a gs_cvb matrix. */
double *gsi_cvb_matrix_block(SUNMatrix A, int k);

/* Direct solver for a gs_cvb matrix: setup inverts each block (a singular block is a
 * recoverable failure, so that CVODE retries with a smaller step). NULL when out of memory. */
SUNLinearSolver gsi_cvb_solver_create(int nblocks, SUNContext ctx);

/* Operations of the serial vector v (and of every later clone of it, which inherits
 * them): compiled = 1 replaces the ones CVODE uses by compiled loops; per_block_norm = 1
 * makes the WRMS norm the largest WRMS norm of one consecutive pair of entries. */
void gsi_cvb_vector_ops(N_Vector v, int compiled, int per_block_norm);

#endif
