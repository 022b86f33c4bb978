/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * model.h - the assumed-mode (AMM) model of the two-link flexible arm.
 *
 * A pure library: parameters in, mode shapes, mass matrix, dynamics,
 * integrator and outputs out.  No I/O, no threads, no HAL.  The observer,
 * the simulated rig and every command use it; nobody else derives the
 * equations.  docs/model.md gives the derivation equation by equation.
 *
 * Coordinates (N = 2 + 2n): theta1, theta2 (joint 2 relative to link 1's
 * tip), q1[0..n-1], q2[0..n-1] (modal amplitudes, m; shapes are
 * normalised so that (1/l) * integral phi^2 dx = 1).
 */
#ifndef FLEXRIG_MODEL_H
#define FLEXRIG_MODEL_H

#include <stdbool.h>
#include <stddef.h>

#include "config/cfg.h"

#define MODEL_MODES_MAX CFG_MODES_MAX
#define MODEL_N_MAX (2 + 2 * MODEL_MODES_MAX) /* generalized coordinates */
#define MODEL_X_MAX (2 * MODEL_N_MAX)         /* state: positions, rates */

/* Assumed modes of one link, clamped at its hub with tip loads (eqs. 20-25). */
struct model_link {
	int n;                               /* modes */
	double l_m, rho_kg_m, ei_Nm2;        /* length, mass per length, EI */
	double tip_mass_kg, tip_inertia_kgm2; /* M_L, J_L of eqs. (24)-(25) */
	double beta_per_m[MODEL_MODES_MAX];  /* roots of eq. (22) over l */
	double gamma[MODEL_MODES_MAX];       /* eq. (21), from the tip conditions */
	double scale[MODEL_MODES_MAX];       /* normalisation factor of eq. (20) */
	double clamped_hz[MODEL_MODES_MAX];  /* eq. (23) */
	/* shape values used by the dynamics and the outputs */
	double phi_tip[MODEL_MODES_MAX];     /* phi(l) */
	double dphi_tip[MODEL_MODES_MAX];    /* phi'(l), 1/m */
	double phi_gauge[MODEL_MODES_MAX];   /* phi(x_g) */
	double ddphi_gauge[MODEL_MODES_MAX]; /* phi''(x_g), 1/m^2 */
	double int_phi[MODEL_MODES_MAX];     /* integral phi dx, m */
	double int_xphi[MODEL_MODES_MAX];    /* integral x phi dx, m^2 */
	double mphi[MODEL_MODES_MAX][MODEL_MODES_MAX]; /* integral phi_i phi_j dx, m */
	double kphi[MODEL_MODES_MAX][MODEL_MODES_MAX]; /* EI integral phi_i'' phi_j'' dx, N/m */
	double modal_mass_kg[MODEL_MODES_MAX]; /* rho int phi^2 + M_L phi(l)^2 + J_L phi'(l)^2 */
	double gauge_x_m, half_thickness_m;
};

/*
 * Axial foreshortening of one link (docs/model.md): with
 * H(x) = int_0^x phi' phi'^T dxi, the point at x moves inward along the
 * link by u(x) = -1/2 q'H(x)q.  The constants integrate H over the mass
 * dm the link carries along its length (link 2: the payload at its tip
 * too): bar = int dm H, g = int dm x H, t3 = int dm phi_a H_bc,
 * t4 = int dm H_ab H_cd.  t3t and t4t hold t3 and t4 with their last two
 * indices swapped, the order in which the dynamics read them.
 */
struct model_fs {
	double tip[MODEL_MODES_MAX][MODEL_MODES_MAX];		      /* H(l), 1/m */
	double bar[MODEL_MODES_MAX][MODEL_MODES_MAX];		      /* kg/m */
	double g[MODEL_MODES_MAX][MODEL_MODES_MAX];		      /* kg */
	double t3[MODEL_MODES_MAX][MODEL_MODES_MAX][MODEL_MODES_MAX]; /* kg/m */
	double t4[MODEL_MODES_MAX][MODEL_MODES_MAX][MODEL_MODES_MAX][MODEL_MODES_MAX]; /* kg/m^2 */
	/* t3 as [a][c][b] and t4 as [a][b][d][c] */
	double t3t[MODEL_MODES_MAX][MODEL_MODES_MAX][MODEL_MODES_MAX];
	double t4t[MODEL_MODES_MAX][MODEL_MODES_MAX][MODEL_MODES_MAX][MODEL_MODES_MAX];
};

struct model_drive {
	double gain_Nm_per_V, viscous_Nms_per_rad, coulomb_Nm, back_emf_Vs_per_rad;
};

/* One instance: constants computed at init, the state, and scratch. */
struct model {
	int n_modes; /* per link */
	int n;       /* generalized coordinates, 2 + 2 n_modes */
	struct model_link link[2];
	double hub_inertia_kgm2[2];
	double hub2_mass_kg, payload_mass_kg, payload_inertia_kgm2;
	struct model_drive drive[2];
	double coulomb_smoothing_rad_per_s;
	/* second-order kinematics: each link shortens along its axis */
	bool foreshortening;
	struct model_fs fs[2];
	double c2[MODEL_N_MAX]; /* link 2's and the payload's first moment about hub 2 */
	double kmat[MODEL_N_MAX][MODEL_N_MAX]; /* K: stiffness, zero on theta rows */
	double dmat[MODEL_N_MAX][MODEL_N_MAX]; /* D: structural damping (modal: all rows) */
	/*
	 * M(pos) = mc + a0 E00 + a1 gg + a2 s_eg + a3 s_pg + a4 s_ec + a5 s_pc,
	 * constant matrices built at init, scalar weights per pose
	 * (dynamics.c, docs/model.md "Mass matrix").
	 */
	double mbasis[6][MODEL_N_MAX * MODEL_N_MAX];
	/* the nonzeros of mbasis[1..5], as (entry, weight index, value) */
	int mb_nnz;
	unsigned short mb_idx[5 * MODEL_N_MAX * MODEL_N_MAX];
	unsigned char mb_w[5 * MODEL_N_MAX * MODEL_N_MAX];
	double mb_val[5 * MODEL_N_MAX * MODEL_N_MAX];
	/*
	 * Block solve (dynamics.c): with a = (theta, q1) and b = q2, M_bb is
	 * constant and M_ab = C + u c_b' varies by one rank, so each solve is
	 * a Schur complement on the a-block.  blk is false if the structure
	 * does not hold, as with foreshortening (then the full matrix is
	 * factorised).
	 */
	bool blk;
	int na, nb;
	double blk_s0[MODEL_N_MAX * MODEL_N_MAX]; /* M_aa(const) - C W C', na x na */
	int blk_nnz;                              /* the pose terms inside the a-block */
	unsigned short blk_idx[5 * MODEL_N_MAX * MODEL_N_MAX];
	unsigned char blk_w[5 * MODEL_N_MAX * MODEL_N_MAX];
	double blk_val[5 * MODEL_N_MAX * MODEL_N_MAX];
	double blk_c[MODEL_N_MAX][MODEL_MODES_MAX];  /* C = M_ab(const), na x nb */
	double blk_wm[MODEL_MODES_MAX][MODEL_MODES_MAX]; /* W = M_bb^-1 */
	double blk_gm[MODEL_MODES_MAX][MODEL_N_MAX]; /* W C', nb x na */
	double blk_cb[MODEL_MODES_MAX];              /* c_b */
	double blk_gv[MODEL_MODES_MAX];              /* W c_b */
	double blk_y[MODEL_N_MAX];                   /* C W c_b */
	double blk_gamma;                            /* c_b' W c_b */
	double g2[MODEL_N_MAX]; /* link 2's absolute rate: omega2 = g2 . vel */
	double p1[MODEL_N_MAX]; /* hub 2's velocity along link 1's normal, / omega1 part */
	double period_s, h_s;   /* loop period, RK4 substep */
	int substeps;
	/* state */
	double x[MODEL_X_MAX]; /* positions then rates */
	double t_s;
};

/* What a step reports: the quantities the rig's sensors see, and more. */
struct model_out {
	double theta_rad[2];    /* hub angles (theta2 relative to link 1) */
	double omega_rad_s[2];  /* hub rates */
	double gauge_defl_m[2]; /* deflection at each gauge */
	double gauge_strain[2]; /* surface strain at each gauge */
	double tip_defl_m[2];   /* deflection at each tip */
};

/*
 * model_init - mode shapes, integrals, K, D, drive; state at rest.
 * @rig: the physical rig; @mc: model options; @period_s: loop period.
 * Context: init.  Return: 0, or -EINVAL with a reason in @err.
 */
int model_init(struct model *m, const struct cfg_rig *rig, const struct cfg_model *mc,
	       double period_s, char *err, size_t errlen);

/*
 * model_link_modes - assumed modes of one clamped link with tip loads:
 * roots of the frequency equation (22) by bracketing + Brent.
 * Context: init.  Return: 0 or -EINVAL.
 */
int model_link_modes(struct model_link *lk, int n, double l_m, double mass_kg, double ei_Nm2,
		     double tip_mass_kg, double tip_inertia_kgm2, double gauge_x_m,
		     double thickness_m);

/*
 * model_freq_eq - left side of the corrected frequency equation (22) at
 * s = beta*l, with mu = M_L/(rho l), j = J_L/(rho l^3).  Context: any.
 */
double model_freq_eq(double s, double mu, double j);

/*
 * model_link_foreshortening - the constants of struct model_fs for link
 * @lk (shapes from model_link_modes) with a point mass @tip_mass_kg at its
 * tip, by Gauss-Legendre quadrature.  Context: init.  Return: 0 or -ENOMEM.
 */
int model_link_foreshortening(const struct model_link *lk, double tip_mass_kg, struct model_fs *fs);

/* Mode shape phi_k(x) and its derivatives (order 0..3).  Context: any. */
double model_shape(const struct model_link *lk, int k, double x_m, int order);

/* Mass matrix M(pos) (eq. 28), n x n row-major in @mm.  Context: RT. */
void model_mass(const struct model *m, const double *pos, double *mm);

/*
 * Coriolis, centrifugal and coupling terms f + g of eq. (28): the
 * velocity-product generalized forces, @c[n].  Context: RT.
 */
void model_bias(const struct model *m, const double *pos, const double *vel, double *c);

/* State derivative: d/dt [pos; vel].  Context: RT.  Return 0, -EDOM if M not SPD. */
int model_deriv(const struct model *m, const double *x, const double volts[2], double *xdot);

/*
 * model_set_substeps - the RK4 substeps of a model_init()ed model: @substeps
 * of them (0: the fewest with omega_max h <= 1), refused if the fastest
 * coupled mode would be unstable; the state goes back to rest.  What
 * model_init does with mc->substeps, without computing the rest again.
 * Context: init.  Return: 0, -EINVAL with a reason in @err, or -EDOM/-ENOMEM.
 */
int model_set_substeps(struct model *m, int substeps, char *err, size_t errlen);

/* Advance one loop period with @substeps RK4 steps at constant volts.  Context: RT. */
int model_step(struct model *m, const double volts[2]);

/* Sensor-level outputs of state @x.  Context: RT. */
void model_outputs(const struct model *m, const double *x, struct model_out *o);

/* Kinetic + strain energy, J.  Context: any. */
double model_energy(const struct model *m, const double *x);

/* Rest at the pose theta = (0, theta2), all rates and modes zero.  Context: RT. */
void model_reset(struct model *m, double theta2_rad);

/*
 * model_linearise - A (2n x 2n) and B (2n x 2) of the model linearised
 * about rest at @theta2_rad: xdot = A x + B volts.  Context: init.
 * Return 0 or -EDOM.
 */
int model_linearise(const struct model *m, double theta2_rad, double *a, double *b);

/*
 * model_coupled_hz - eigenfrequencies (Hz, ascending) of the undamped
 * model linearised about @theta2_rad with the hubs free; the two rigid
 * modes (0 Hz) are left out, so @hz gets 2*n_modes values.
 * Context: init.  Return: count, or -errno.
 */
int model_coupled_hz(const struct model *m, double theta2_rad, double *hz);

/* One flexible coupled mode of the linearised model: poles -zeta wn +/- i wd. */
struct model_mode {
	double natural_hz;    /* wn / 2 pi = |pole| / 2 pi */
	double damping_ratio; /* zeta = -Re(pole) / |pole| */
	double damped_hz;     /* wd / 2 pi = Im(pole) / 2 pi */
};

/*
 * model_damped_modes - the flexible modes of the damped model linearised
 * about rest at @theta2_rad (model_linearise, hub drives' damping
 * included), from the eigenvalues of A: each complex pair is one mode;
 * @modes gets them by natural frequency, ascending, at most 2*n_modes.
 * Real eigenvalues (the hubs' rigid motion, or an overdamped mode) are
 * left out.  Context: init (GSL's eigensolver allocates).
 * Return: the count, or -ENOMEM / -EDOM.
 */
int model_damped_modes(const struct model *m, double theta2_rad, struct model_mode *modes);

/*
 * model_coupled_modes - the undamped coupled modes at rest at @theta2_rad,
 * K v = w^2 M0 v: @lam gets the eigenvalues w^2 ascending (the two rigid
 * ones, about 0, first), @vec (n x n, row-major, column k = mode k) the
 * modes scaled so that v' M0 v = 1, @mm0 the mass matrix M0 (n x n).
 * Context: init.  Return: 0 or -EDOM.
 */
int model_coupled_modes(const struct model *m, double theta2_rad, double *lam, double *vec,
			double *mm0);

/*
 * model_modal_damping - D from the coupled modes at rest at @theta2_rad:
 * every flexible mode gets damping ratio @zeta, the hubs' rigid motion
 * none.  Context: init.  Return: 0 or -errno.
 */
int model_modal_damping(struct model *m, double zeta, double theta2_rad);

/* Cholesky solve of an SPD n x n system in place: @a is destroyed, @b becomes x. */
int model_spd_solve(int n, double *a, double *b);

#endif
