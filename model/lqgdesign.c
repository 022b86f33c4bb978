/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lqgdesign.c - the Kalman filter and the LQR designed on the AMM model
 * (lqgdesign.h): linearisation at rest (model_linearise), exact ZOH
 * discretisation, noise in physical units, the filter's and the
 * regulator's DAREs (model/lqg.c), modal truncation of the design, the
 * quasi-static reference, and the closed loop's poles.  Init only.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "config/errmsg.h"
#include "model/lqgdesign.h"

#define NX MODEL_X_MAX

static void zero(double *a, int n)
{
	memset(a, 0, sizeof(double) * (size_t)n);
}

int lqg_plant_make(struct lqg_plant *p, const struct model *m, const struct cfg *c, char *err,
		   size_t errlen)
{
	int n = m->n, nx = 2 * n, ret;
	double a[NX * NX], b[NX * LQG_NU];

	memset(p, 0, sizeof(*p));
	p->n = nx;
	p->period_s = m->period_s;
	ret = model_linearise(m, c->model.pose_theta2_rad, a, b);
	if (!ret)
		ret = lqg_c2d(nx, LQG_NU, a, b, m->period_s, p->phi, p->gam);
	if (ret) {
		errmsg(err, errlen, "the model cannot be linearised and discretised (%s)",
		       strerror(-ret));
		return ret;
	}
	/*
	 * Measurements: the hub angles, and what each bridge reads.  A bridge
	 * measures the strain, the curvature w''(x_g); its calibration in metres
	 * (backend.bridges[].m_per_V, docs/hal.md) is a static tip-load one, so
	 * the HAL's "deflection" is that load's deflection for the measured
	 * curvature, x_g^2 (3l - x_g) / (6 (l - x_g)) w''(x_g) (eqs. 19-20 give
	 * w'').  For the first mode that is nearly w(x_g); for the second it is
	 * not (0.62 and 0.12 of w(x_g) on the paper rig), and a filter that
	 * took the reading as w(x_g) chattered at 10 ms.
	 */
	for (int j = 0; j < 2; j++) {
		const struct model_link *lk = &m->link[j];
		int q0 = 2 + j * m->n_modes;
		double xg = lk->gauge_x_m, l = lk->l_m;
		double cal_m2 = xg * xg * (3 * l - xg) / (6 * (l - xg));

		p->c[j * nx + j] = 1;
		p->tip[j][j] = 1;
		for (int k = 0; k < m->n_modes; k++) {
			p->c[(2 + j) * nx + q0 + k] = cal_m2 * lk->ddphi_gauge[k];
			p->tip[j][q0 + k] = lk->phi_tip[k] / lk->l_m;
		}
	}
	return 0;
}

void lqg_noise_defaults(const struct cfg *c, double v_sd[LQG_NY])
{
	const struct cfg_estimator *ce = &c->estimator;
	const struct cfg_sim *s = &c->backend.sim;
	/* the ADC's step, uniform: its variance is lsb^2 / 12 */
	double lsb = 2 * s->adc_range_V / exp2(s->adc_bits);
	double bridge_V = sqrt(s->noise_V * s->noise_V + lsb * lsb / 12);

	for (int j = 0; j < 2; j++) {
		v_sd[j] = ce->encoder_noise_rad[j] > 0
			      ? ce->encoder_noise_rad[j]
			      : 2 * M_PI / c->backend.encoders[j].counts_per_rev / sqrt(12);
		v_sd[2 + j] = ce->gauge_noise_m[j] > 0
				  ? ce->gauge_noise_m[j]
				  : bridge_V * fabs(c->backend.bridges[j].m_per_V);
	}
}

int lqg_design_model_init(struct model *m, const struct cfg *c, double period_s, char *err,
			  size_t errlen)
{
	struct cfg_rig rig = c->rig;
	double f = 1 - c->control.lqr.payload_margin;

	rig.payload_mass_kg *= f;
	rig.payload_inertia_kgm2 *= f;
	/* a linear design has no place for a sign function: linearised at rest,
	 * model.coulomb_smoothing_rad_per_s would make the friction a damping
	 * c / w_s that no moving hub has (0.02 N m s/rad for 2e-4 N m) */
	for (int j = 0; j < 2; j++)
		rig.drive[j].coulomb_Nm = 0;
	return model_init(m, &rig, &c->model, period_s, err, errlen);
}

/* The generalized-force columns of the process noise: a torque at each hub, a force at each tip on
 * its link's modes. */
static int noise_input(const struct model *m, const struct cfg *c, double *bw)
{
	int n = m->n, nx = 2 * n;
	double pos[MODEL_N_MAX] = {0}, mm[MODEL_N_MAX * MODEL_N_MAX], f[MODEL_N_MAX];

	pos[1] = c->model.pose_theta2_rad;
	zero(bw, nx * 4);
	for (int col = 0; col < 4; col++) {
		int j = col % 2;

		zero(f, n);
		if (col < 2) {
			f[j] = 1;
		} else {
			for (int k = 0; k < m->n_modes; k++)
				f[2 + j * m->n_modes + k] = m->link[j].phi_tip[k];
		}
		model_mass(m, pos, mm);
		if (model_spd_solve(n, mm, f))
			return -EDOM;
		for (int i = 0; i < n; i++)
			bw[(n + i) * 4 + col] = f[i];
	}
	return 0;
}

int lqg_est_design(struct lqg_est *k, const struct model *m, const struct cfg *c, char *err,
		   size_t errlen)
{
	const struct cfg_estimator *ce = &c->estimator;
	double bw[NX * 4], phi[NX * NX], gw[NX * 4], v[LQG_NY * LQG_NY] = {0};
	double *w = k->w, *pm = k->p_prior, ikc[NX * NX];
	char why[256];
	int nx, ret;

	memset(k, 0, sizeof(*k));
	ret = lqg_plant_make(&k->p, m, c, err, errlen);
	if (ret)
		return ret;
	nx = k->p.n;
	lqg_noise_defaults(c, k->v_sd);
	for (int i = 0; i < LQG_NY; i++)
		v[i * LQG_NY + i] = k->v_sd[i] * k->v_sd[i];
	for (int j = 0; j < 2; j++) {
		k->w_sd[j] = ce->torque_noise_Nm[j];
		k->w_sd[2 + j] = ce->tip_force_noise_N[j];
	}
	/* W = Gw diag(sigma^2) Gw', the disturbances held over each period as the volts are */
	ret = noise_input(m, c, bw);
	if (!ret) {
		double a[NX * NX], b[NX * LQG_NU];

		ret = model_linearise(m, c->model.pose_theta2_rad, a, b);
		if (!ret)
			ret = lqg_c2d(nx, 4, a, bw, m->period_s, phi, gw);
	}
	if (ret) {
		errmsg(err, errlen, "the process noise cannot be discretised (%s)", strerror(-ret));
		return ret;
	}
	for (int i = 0; i < nx; i++)
		for (int j = 0; j < nx; j++) {
			double s = 0;
			for (int t = 0; t < 4; t++)
				s += gw[i * 4 + t] * k->w_sd[t] * k->w_sd[t] * gw[j * 4 + t];
			w[i * nx + j] = s;
		}
	ret = lqg_kalman(nx, LQG_NY, k->p.phi, k->p.c, w, v, pm, k->s, k->m, why, sizeof(why));
	if (ret) {
		errmsg(err, errlen, "no steady-state Kalman filter: %s", why);
		return ret;
	}
	ret = lqg_inv(LQG_NY, k->s, k->s_inv);
	if (ret) {
		errmsg(err, errlen, "the innovation covariance is singular");
		return ret;
	}
	for (int i = 0; i < LQG_NY; i++)
		k->s_sd[i] = sqrt(k->s[i * LQG_NY + i]);
	/* a-posteriori covariance (I - M C) P, and the filter's poles (I - M C) Phi */
	for (int i = 0; i < nx; i++)
		for (int j = 0; j < nx; j++) {
			double s = i == j;
			for (int t = 0; t < LQG_NY; t++)
				s -= k->m[i * LQG_NY + t] * k->p.c[t * nx + j];
			ikc[i * nx + j] = s;
		}
	for (int j = 0; j < 2; j++) {
		double var = 0;
		for (int a = 0; a < nx; a++)
			for (int b = 0; b < nx; b++) {
				double post = 0;
				for (int t = 0; t < nx; t++)
					post += ikc[a * nx + t] * pm[t * nx + b];
				var += k->p.tip[j][a] * post * k->p.tip[j][b];
			}
		k->tip_sd_rad[j] = sqrt(fmax(var, 0));
	}
	{
		double f[NX * NX];
		for (int i = 0; i < nx; i++)
			for (int j = 0; j < nx; j++) {
				double s = 0;
				for (int t = 0; t < nx; t++)
					s += ikc[i * nx + t] * k->p.phi[t * nx + j];
				f[i * nx + j] = s;
			}
		ret = lqg_radii(nx, f, k->radii);
		if (ret) {
			errmsg(err, errlen, "the filter's poles: %s", strerror(-ret));
			return ret;
		}
	}
	return 0;
}

/* Drive damping at zero rate, as model_linearise has it: viscous, back-EMF, Coulomb. */
static double drive_damping(const struct model *m, int j)
{
	const struct model_drive *d = &m->drive[j];

	return d->viscous_Nms_per_rad + d->gain_Nm_per_V * d->back_emf_Vs_per_rad +
	       d->coulomb_Nm / m->coulomb_smoothing_rad_per_s;
}

/* The quasi-static reference: the bending a hub acceleration causes, and its torque. */
static int reference(struct lqg_ctl *g, const struct model *m, const struct cfg *c)
{
	int n = m->n, nf = n - 2;
	double pos[MODEL_N_MAX] = {0}, mm[MODEL_N_MAX * MODEL_N_MAX];
	double kff[MODEL_N_MAX * MODEL_N_MAX], rhs[MODEL_N_MAX];

	pos[1] = c->model.pose_theta2_rad;
	model_mass(m, pos, mm);
	for (int j = 0; j < 2; j++) {
		/* K_ff q_f = -M_fh e_j: the links bend until their stiffness carries the
		 * inertia of their own acceleration with the hubs (eq. 28, q'' = 0) */
		for (int a = 0; a < nf; a++) {
			rhs[a] = -mm[(2 + a) * n + j];
			for (int b = 0; b < nf; b++)
				kff[a * nf + b] = m->kmat[2 + a][2 + b];
		}
		if (model_spd_solve(nf, kff, rhs))
			return -EDOM;
		for (int a = 0; a < n; a++)
			g->fq[a][j] = a < 2 ? 0 : rhs[a - 2];
	}
	/* the hub torques of that motion, M_hh acc + M_hf q_f'' (q_f'' ~ 0), over each gain */
	for (int i = 0; i < 2; i++) {
		for (int j = 0; j < 2; j++)
			g->fu[i][j] = mm[i * n + j] / m->drive[i].gain_Nm_per_V;
		g->fv[i] = drive_damping(m, i) / m->drive[i].gain_Nm_per_V;
	}
	for (int j = 0; j < 2; j++)
		for (int k = 0; k < m->n_modes; k++)
			g->tip_q[j][2 + j * m->n_modes + k] =
			    m->link[j].phi_tip[k] / m->link[j].l_m;
	return 0;
}

/*
 * The closed loop on plant @o with Kalman filter @k and gains @g:
 * [x; x(k|k-1); z; u(k-1)], z the integrals of the tracked angles (none
 * without integral action).
 */
static int observer_loop(const struct lqg_plant *o, const struct lqg_est *k,
			 const struct lqg_ctl *g, double *cl, int *ncl)
{
	int no = o->n, nk = k->p.n, ni = g->ni, iz = no + nk, iv = no + nk + ni;
	int n = no + nk + ni + LQG_NU;
	double e[NX * NX], mco[NX * NX], ux[LQG_NU * NX], up[LQG_NU * NX], uv[LQG_NU * LQG_NU];
	double kx[LQG_NU * NX], t1[NX * NX];

	if (n > LQG_CL_MAX)
		return -EINVAL;
	for (int i = 0; i < LQG_NU; i++) {
		for (int j = 0; j < nk; j++)
			kx[i * nk + j] = g->kx[i][j];
		for (int j = 0; j < LQG_NU; j++)
			uv[i * LQG_NU + j] = -g->ku[i][j];
	}
	/* E = I - M Ck, M Co */
	for (int i = 0; i < nk; i++) {
		for (int j = 0; j < nk; j++) {
			double s = i == j;
			for (int t = 0; t < LQG_NY; t++)
				s -= k->m[i * LQG_NY + t] * k->p.c[t * nk + j];
			e[i * nk + j] = s;
		}
		for (int j = 0; j < no; j++) {
			double s = 0;
			for (int t = 0; t < LQG_NY; t++)
				s += k->m[i * LQG_NY + t] * o->c[t * no + j];
			mco[i * no + j] = s;
		}
	}
	/* u = Ux x + Up p + Uv v */
	lqg_matmul(LQG_NU, nk, no, kx, mco, ux);
	lqg_matmul(LQG_NU, nk, nk, kx, e, up);
	for (int i = 0; i < LQG_NU * no; i++)
		ux[i] = -ux[i];
	for (int i = 0; i < LQG_NU * nk; i++)
		up[i] = -up[i];
	memset(cl, 0, sizeof(double) * (size_t)(n * n));
	/* x+ = Phi_o x + Gam_o u */
	for (int i = 0; i < no; i++) {
		for (int j = 0; j < no; j++) {
			double s = o->phi[i * no + j];
			for (int t = 0; t < LQG_NU; t++)
				s += o->gam[i * LQG_NU + t] * ux[t * no + j];
			cl[i * n + j] = s;
		}
		for (int j = 0; j < nk; j++) {
			double s = 0;
			for (int t = 0; t < LQG_NU; t++)
				s += o->gam[i * LQG_NU + t] * up[t * nk + j];
			cl[i * n + no + j] = s;
		}
		for (int j = 0; j < LQG_NU; j++) {
			double s = 0;
			for (int t = 0; t < LQG_NU; t++)
				s += o->gam[i * LQG_NU + t] * uv[t * LQG_NU + j];
			cl[i * n + iv + j] = s;
		}
		for (int j = 0; j < ni; j++) {
			double s = 0;
			for (int t = 0; t < LQG_NU; t++)
				s -= o->gam[i * LQG_NU + t] * g->ki[t][j];
			cl[i * n + iz + j] = s;
		}
	}
	/* p+ = Phi_k (E p + M Co x) + Gam_k u */
	lqg_matmul(nk, nk, no, k->p.phi, mco, t1);
	for (int i = 0; i < nk; i++) {
		int r = no + i;
		for (int j = 0; j < no; j++) {
			double s = t1[i * no + j];
			for (int t = 0; t < LQG_NU; t++)
				s += k->p.gam[i * LQG_NU + t] * ux[t * no + j];
			cl[r * n + j] = s;
		}
	}
	lqg_matmul(nk, nk, nk, k->p.phi, e, t1);
	for (int i = 0; i < nk; i++) {
		int r = no + i;
		for (int j = 0; j < nk; j++) {
			double s = t1[i * nk + j];
			for (int t = 0; t < LQG_NU; t++)
				s += k->p.gam[i * LQG_NU + t] * up[t * nk + j];
			cl[r * n + no + j] = s;
		}
		for (int j = 0; j < LQG_NU; j++) {
			double s = 0;
			for (int t = 0; t < LQG_NU; t++)
				s += k->p.gam[i * LQG_NU + t] * uv[t * LQG_NU + j];
			cl[r * n + iv + j] = s;
		}
		for (int j = 0; j < ni; j++) {
			double s = 0;
			for (int t = 0; t < LQG_NU; t++)
				s -= k->p.gam[i * LQG_NU + t] * g->ki[t][j];
			cl[r * n + iz + j] = s;
		}
	}
	/* z+ = z + T ang (E p + M Co x) */
	for (int i = 0; i < ni; i++) {
		int r = iz + i;
		for (int j = 0; j < no; j++) {
			double s = 0;
			for (int t = 0; t < nk; t++)
				s += g->ang[i][t] * mco[t * no + j];
			cl[r * n + j] = o->period_s * s;
		}
		for (int j = 0; j < nk; j++) {
			double s = 0;
			for (int t = 0; t < nk; t++)
				s += g->ang[i][t] * e[t * nk + j];
			cl[r * n + no + j] = o->period_s * s;
		}
		cl[r * n + r] = 1;
	}
	/* v+ = u */
	for (int i = 0; i < LQG_NU; i++) {
		int r = iv + i;
		for (int j = 0; j < no; j++)
			cl[r * n + j] = ux[i * no + j];
		for (int j = 0; j < nk; j++)
			cl[r * n + no + j] = up[i * nk + j];
		for (int j = 0; j < ni; j++)
			cl[r * n + iz + j] = -g->ki[i][j];
		for (int j = 0; j < LQG_NU; j++)
			cl[r * n + iv + j] = uv[i * LQG_NU + j];
	}
	*ncl = n;
	return 0;
}

/* The regulator's design, step by step: its matrices, sized for the largest model. */
struct ctl_work {
	int n, nx, nq, nr, ni, na;
	double eb[NX * LQG_N_MAX], pb[LQG_N_MAX * NX];		      /* q = E eta, eta = P q */
	double phir[LQG_N_MAX * LQG_N_MAX], gamr[LQG_N_MAX * LQG_NU]; /* reduced, discrete */
	double czr[8 * LQG_N_MAX], wz[8]; /* weighted outputs, weights */
	double aa[LQG_N_MAX * LQG_N_MAX], ba[LQG_N_MAX * LQG_NU], qa[LQG_N_MAX * LQG_N_MAX];
	double ra[LQG_NU * LQG_NU], la[LQG_N_MAX * LQG_NU], ka[LQG_NU * LQG_N_MAX];
	double xa[LQG_N_MAX * LQG_N_MAX], t1[LQG_N_MAX * LQG_N_MAX];
};

/* The kept and dropped coupled modes, and the reduced model's discrete Phi and Gamma. */
static int ctl_reduce(struct lqg_ctl *g, struct ctl_work *wk, const struct model *dm,
		      const struct cfg *c, char *err, size_t errlen)
{
	int n = wk->n, nx = wk->nx, nq = wk->nq, nr = wk->nr, ret;
	double lam[MODEL_N_MAX], vec[MODEL_N_MAX * MODEL_N_MAX], mm0[MODEL_N_MAX * MODEL_N_MAX];
	double a[NX * NX], b[NX * LQG_NU], ar[LQG_N_MAX * LQG_N_MAX], br[LQG_N_MAX * LQG_NU];

	ret = model_coupled_modes(dm, c->model.pose_theta2_rad, lam, vec, mm0);
	if (!ret)
		ret = model_linearise(dm, c->model.pose_theta2_rad, a, b);
	if (!ret)
		ret = reference(g, dm, c);
	if (ret) {
		errmsg(err, errlen, "the design model's modes: %s", strerror(-ret));
		return ret;
	}
	for (int i = 0; i < g->modes; i++)
		g->kept_hz[i] = sqrt(fmax(lam[2 + i], 0)) / (2 * M_PI);
	for (int i = 2 + g->modes; i < n; i++)
		g->dropped_hz[g->n_dropped++] = sqrt(fmax(lam[i], 0)) / (2 * M_PI);
	/* modal truncation: q = V_r eta, eta = V_r' M0 q (V' M0 V = I), rates alike */
	zero(wk->eb, nx * nr);
	zero(wk->pb, nr * nx);
	for (int i = 0; i < n; i++)
		for (int r = 0; r < nq; r++) {
			double p = 0;
			for (int s = 0; s < n; s++)
				p += vec[s * n + r] * mm0[s * n + i];
			wk->eb[i * nr + r] = wk->eb[(n + i) * nr + nq + r] = vec[i * n + r];
			wk->pb[r * nx + i] = wk->pb[(nq + r) * nx + n + i] = p;
		}
	lqg_matmul(nr, nx, nx, wk->pb, a, wk->t1);
	lqg_matmul(nr, nx, nr, wk->t1, wk->eb, ar);
	lqg_matmul(nr, nx, LQG_NU, wk->pb, b, br);
	ret = lqg_c2d(nr, LQG_NU, ar, br, dm->period_s, wk->phir, wk->gamr);
	if (ret)
		errmsg(err, errlen, "the design model cannot be discretised (%s)", strerror(-ret));
	return ret;
}

/* The weighted outputs on the reduced state: angle error, hub rate, tip deflection, tip rate. */
static void ctl_outputs(const struct lqg_ctl *g, struct ctl_work *wk, const struct model *dm,
			const struct cfg_lqr *w)
{
	int n = wk->n, nx = wk->nx;
	double cz[8 * NX];

	zero(cz, 8 * nx);
	for (int j = 0; j < 2; j++) {
		cz[j * nx + j] = 1;
		cz[(2 + j) * nx + n + j] = 1;
		for (int q = 2; q < n; q++) {
			double tq = g->tip_q[j][q] * dm->link[j].l_m; /* phi(l): deflection per q */
			if (g->tip)
				cz[j * nx + q] = g->tip_q[j][q];
			cz[(4 + j) * nx + q] = tq;
			cz[(6 + j) * nx + n + q] = tq;
		}
		wk->wz[j] = 1 / (w->angle_rad[j] * w->angle_rad[j]);
		wk->wz[2 + j] = 1 / (w->hub_rate_rad_per_s[j] * w->hub_rate_rad_per_s[j]);
		wk->wz[4 + j] = 1 / (w->tip_deflection_m[j] * w->tip_deflection_m[j]);
		wk->wz[6 + j] = 1 / (w->tip_rate_m_per_s[j] * w->tip_rate_m_per_s[j]);
	}
	lqg_matmul(8, nx, wk->nr, cz, wk->eb, wk->czr);
}

/*
 * The previous volts join the state so that their change costs too:
 * [eta; v]+ = [Phi 0; 0 0] [eta; v] + [Gam; I] u, with the cost
 * z'Wz + u'Ru + (u - v)'S(u - v), i.e. Q = diag(Cz'WCz, S), R + S and
 * the cross term L = [0; -S].  With integral action the hub angles'
 * integrals i join between them, i+ = i + T Ch eta, weighted
 * 1 / control.lqr.integral_rad_s^2: at rest the tip is where the hub
 * is, and the hub's estimate is the encoder's, not the gauges' noisier
 * bending, so tip feedback integrates the hub's error too.
 */
static void ctl_augment(struct ctl_work *wk, const struct cfg_lqr *w, double t)
{
	int nr = wk->nr, na = wk->na, ni = wk->ni, iv = nr + ni;

	zero(wk->aa, na * na);
	zero(wk->ba, na * LQG_NU);
	zero(wk->qa, na * na);
	zero(wk->ra, LQG_NU * LQG_NU);
	zero(wk->la, na * LQG_NU);
	for (int i = 0; i < nr; i++) {
		for (int j = 0; j < nr; j++) {
			double s = 0;
			wk->aa[i * na + j] = wk->phir[i * nr + j];
			for (int o = 0; o < 8; o++)
				s += wk->czr[o * nr + i] * wk->wz[o] * wk->czr[o * nr + j];
			wk->qa[i * na + j] = s;
		}
		for (int j = 0; j < LQG_NU; j++)
			wk->ba[i * LQG_NU + j] = wk->gamr[i * LQG_NU + j];
	}
	for (int j = 0; j < ni; j++) {
		int r = nr + j;
		wk->aa[r * na + r] = 1;
		for (int c = 0; c < nr; c++) /* the hub angle: its row of q = E eta */
			wk->aa[r * na + c] = t * wk->eb[j * nr + c];
		wk->qa[r * na + r] = 1 / (w->integral_rad_s[j] * w->integral_rad_s[j]);
	}
	for (int j = 0; j < LQG_NU; j++) {
		double rate = w->volts_rate_V_per_s[j] * t, s = 1 / (rate * rate);
		wk->ba[(iv + j) * LQG_NU + j] = 1;
		wk->qa[(iv + j) * na + iv + j] = s;
		wk->ra[j * LQG_NU + j] = 1 / (w->volts_V[j] * w->volts_V[j]) + s;
		wk->la[(iv + j) * LQG_NU + j] = -s;
	}
}

/* The LQR on the augmented design, its gains on the reduced and the full state, its poles. */
static int ctl_gains(struct lqg_ctl *g, struct ctl_work *wk, char *err, size_t errlen)
{
	int nx = wk->nx, nr = wk->nr, na = wk->na, iv = nr + wk->ni, ret;
	char why[256];

	ret = lqg_dlqr(na, LQG_NU, wk->aa, wk->ba, wk->qa, wk->ra, wk->la, wk->ka, wk->xa, why,
		       sizeof(why));
	if (ret) {
		errmsg(err, errlen, "no LQR: %s", why);
		return ret;
	}
	g->dare_residual =
	    lqg_dare_residual(na, LQG_NU, wk->aa, wk->ba, wk->qa, wk->ra, wk->la, wk->xa);
	for (int i = 0; i < LQG_NU; i++) {
		for (int j = 0; j < nr; j++)
			g->kz[i][j] = wk->ka[i * na + j];
		for (int j = 0; j < LQG_NU; j++)
			g->ku[i][j] = wk->ka[i * na + iv + j];
		for (int j = 0; j < wk->ni; j++)
			g->ki[i][j] = wk->ka[i * na + nr + j];
		/* on the estimate: kx = kz P */
		for (int j = 0; j < nx; j++) {
			double s = 0;
			for (int r = 0; r < nr; r++)
				s += wk->ka[i * na + r] * wk->pb[r * nx + j];
			g->kx[i][j] = s;
		}
	}
	/* the design's own closed loop, aa - ba ka */
	for (int i = 0; i < na; i++)
		for (int j = 0; j < na; j++) {
			double s = wk->aa[i * na + j];
			for (int u = 0; u < LQG_NU; u++)
				s -= wk->ba[i * LQG_NU + u] * wk->ka[u * na + j];
			wk->t1[i * na + j] = s;
		}
	g->n_design_radii = na;
	ret = lqg_radii(na, wk->t1, g->design_radii);
	if (ret)
		errmsg(err, errlen, "the design's poles: %s", strerror(-ret));
	return ret;
}

/* The margins against control.lqr's minimums (0 = none): -EDOM with @err naming the first short. */
static int ctl_margins_check(const struct lqg_margins *mg, const struct cfg_lqr *w, char *err,
			     size_t errlen)
{
	for (int i = 0; i < LQG_NU; i++) {
		const struct lqg_margin *m = &mg->in[i];
		double up_db = 20 * log10(m->gm_up), down_db = -20 * log10(m->gm_down);

		if (w->min_gain_margin_dB > 0 && !(fmin(up_db, down_db) >= w->min_gain_margin_dB)) {
			errmsg(err, errlen,
			       "the loop broken at joint %d's input has a gain margin of %s%.3g dB "
			       "(x%.4g), below control.lqr.min_gain_margin_dB %.3g",
			       i + 1, up_db <= down_db ? "+" : "-", fmin(up_db, down_db),
			       up_db <= down_db ? m->gm_up : m->gm_down, w->min_gain_margin_dB);
			return -EDOM;
		}
		if (w->min_phase_margin_deg > 0 && !(m->pm_deg >= w->min_phase_margin_deg)) {
			errmsg(err, errlen,
			       "the loop broken at joint %d's input has a phase margin of %.3g deg "
			       "at %.3g Hz, below control.lqr.min_phase_margin_deg %.3g",
			       i + 1, m->pm_deg, m->pm_hz, w->min_phase_margin_deg);
			return -EDOM;
		}
		if (w->min_disk_margin > 0 && !(m->disk_alpha >= w->min_disk_margin)) {
			errmsg(err, errlen,
			       "the loop broken at joint %d's input has a disk margin of %.3g "
			       "(gain x%.3g to x%.3g, phase +/-%.3g deg), below "
			       "control.lqr.min_disk_margin %.3g",
			       i + 1, m->disk_alpha, m->disk_gain_lo, m->disk_gain_hi,
			       m->disk_phase_deg, w->min_disk_margin);
			return -EDOM;
		}
	}
	return 0;
}

/* The same estimator and gains on the observer model: its closed loop must be stable enough. */
static int ctl_on_observer(struct lqg_ctl *g, const struct lqg_est *k, const struct model *dm,
			   const struct model *om, const struct cfg *c, char *err, size_t errlen)
{
	double cl[LQG_CL_MAX * LQG_CL_MAX], t = dm->period_s;
	const struct cfg_lqr *w = &c->control.lqr;
	struct lqg_plant *op;
	int ret;

	op = malloc(sizeof(*op));
	if (!op) {
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	ret = lqg_plant_make(op, om, c, err, errlen);
	if (!ret)
		ret = observer_loop(op, k, g, cl, &g->n_obs_radii);
	if (!ret)
		ret = lqg_radii(g->n_obs_radii, cl, g->obs_radii);
	if (!ret && g->obs_radii[0] < 1)
		ret = lqg_margins_of(&g->margins, cl, g->n_obs_radii, op->n, t, op->gam);
	free(op);
	if (ret) {
		errmsg(err, errlen, "the closed loop on the observer model: %s", strerror(-ret));
		return ret;
	}
	if (!(g->obs_radii[0] < 1)) {
		errmsg(
		    err, errlen,
		    "the closed loop is unstable on the observer model: a pole of radius %.6g "
		    "per tick (the design model assumes %.4g kg of payload, the observer %.4g kg)",
		    g->obs_radii[0], dm->payload_mass_kg, om->payload_mass_kg);
		return -EDOM;
	}
	if (!(g->obs_radii[0] <= w->max_pole_radius)) {
		errmsg(err, errlen,
		       "the closed loop on the observer model has a pole of radius %.6g per tick, "
		       "beyond control.lqr.max_pole_radius %.6g (a time constant of %.3g s): "
		       "too close to the unit circle",
		       g->obs_radii[0], w->max_pole_radius, -t / log(g->obs_radii[0]));
		return -EDOM;
	}
	return ctl_margins_check(&g->margins, w, err, errlen);
}

int lqg_ctl_design(struct lqg_ctl *g, const struct lqg_est *k, const struct model *dm,
		   const struct model *om, const struct cfg *c, char *err, size_t errlen)
{
	struct ctl_work work, *wk = &work;
	int ret;

	memset(g, 0, sizeof(*g));
	g->n = 2 * dm->n;
	g->tip = c->control.feedback == CFG_FEEDBACK_TIP;
	g->design_payload_kg = dm->payload_mass_kg;
	g->modes = c->control.design_modes ? c->control.design_modes : 2 * dm->n_modes;
	if (g->modes > 2 * dm->n_modes) {
		errmsg(err, errlen, "the model has %d coupled flexible modes, asked for %d",
		       2 * dm->n_modes, g->modes);
		return -EINVAL;
	}
	wk->n = dm->n;
	wk->nx = 2 * dm->n;
	wk->nq = 2 + g->modes;
	wk->nr = g->nr = 2 * wk->nq;
	wk->ni = g->ni =
	    c->control.lqr.integral_rad_s[0] > 0 || c->control.lqr.integral_rad_s[1] > 0 ? 2 : 0;
	for (int j = 0; j < g->ni; j++)
		if (!(c->control.lqr.integral_rad_s[j] > 0)) {
			errmsg(err, errlen,
			       "control.lqr.integral_rad_s: integral action on one joint "
			       "needs it on both (joint %d has 0)",
			       j + 1);
			return -EINVAL;
		}
	wk->na = wk->nr + wk->ni + LQG_NU;
	ret = ctl_reduce(g, wk, dm, c, err, errlen);
	for (int j = 0; !ret && j < 2; j++)
		g->ang[j][j] = 1;
	if (!ret) {
		ctl_outputs(g, wk, dm, &c->control.lqr);
		ctl_augment(wk, &c->control.lqr, dm->period_s);
		ret = ctl_gains(g, wk, err, errlen);
	}
	if (!ret)
		ret = ctl_on_observer(g, k, dm, om, c, err, errlen);
	return ret;
}

int lqg_design_margins(const struct cfg *c, struct lqg_margins *mg, char *err, size_t errlen)
{
	struct {
		struct model om, dm;
		struct lqg_est k;
		struct lqg_ctl g;
	} * w;
	double period_s = c->loop.period_ms * 1e-3;
	int ret;

	memset(mg, 0, sizeof(*mg));
	if (c->control.type != CFG_CONTROL_LQR || c->estimator.type != CFG_ESTIMATOR_KALMAN)
		return 0;
	w = malloc(sizeof(*w));
	if (!w) {
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	ret = model_init(&w->om, &c->rig, &c->model, period_s, err, errlen);
	if (!ret)
		ret = lqg_design_model_init(&w->dm, c, period_s, err, errlen);
	if (!ret)
		ret = lqg_est_design(&w->k, &w->dm, c, err, errlen);
	if (!ret)
		ret = lqg_ctl_design(&w->g, &w->k, &w->dm, &w->om, c, err, errlen);
	if (!ret)
		*mg = w->g.margins;
	free(w);
	return ret;
}

static void print_radii(FILE *f, const char *what, const double *r, int n)
{
	fprintf(f, "#   %s (%d):", what, n);
	for (int i = 0; i < n; i++)
		fprintf(f, "%s%.4f", i % 10 == 0 ? "\n#     " : " ", r[i]);
	fputc('\n', f);
}

void lqg_est_print(const struct lqg_est *k, FILE *f)
{
	int nx = k->p.n;

	fprintf(f, "# estimator: steady-state Kalman filter, %d states, at %.4g ms\n", nx,
		k->p.period_s * 1e3);
	fprintf(f,
		"#   measurement noise (1 sigma): encoders %.4g, %.4g mrad; gauges %.4g, %.4g um\n",
		k->v_sd[0] * 1e3, k->v_sd[1] * 1e3, k->v_sd[2] * 1e6, k->v_sd[3] * 1e6);
	fprintf(
	    f, "#   process noise (1 sigma): hub torques %.4g, %.4g N m; tip forces %.4g, %.4g N\n",
	    k->w_sd[0], k->w_sd[1], k->w_sd[2], k->w_sd[3]);
	fprintf(f, "#   innovation sigma: theta %.4g, %.4g mrad; gauges %.4g, %.4g um\n",
		k->s_sd[0] * 1e3, k->s_sd[1] * 1e3, k->s_sd[2] * 1e6, k->s_sd[3] * 1e6);
	fprintf(f, "#   tip angle sigma (a posteriori): %.4g, %.4g mrad\n", k->tip_sd_rad[0] * 1e3,
		k->tip_sd_rad[1] * 1e3);
	print_radii(f, "filter pole radii per tick, (I - M C) Phi", k->radii, nx);
}

void lqg_ctl_print(const struct lqg_ctl *g, FILE *f)
{
	fprintf(f,
		"# lqr: designed for %.4g kg of payload on the rigid motion and %d coupled mode%s",
		g->design_payload_kg, g->modes, g->modes == 1 ? "" : "s");
	for (int i = 0; i < g->modes; i++)
		fprintf(f, "%s%.2f", i ? ", " : " (", g->kept_hz[i]);
	fprintf(f, "%s", g->modes ? " Hz)" : "");
	for (int i = 0; i < g->n_dropped; i++)
		fprintf(f, "%s%.2f", i ? ", " : "; left out ", g->dropped_hz[i]);
	fprintf(f, "%s\n", g->n_dropped ? " Hz" : "");
	fprintf(f, "#   feedback on the %s angle; DARE residual %.2g\n", g->tip ? "tip" : "hub",
		g->dare_residual);
	for (int i = 0; i < LQG_NU; i++) {
		fprintf(
		    f,
		    "#   joint %d gains: on theta1, theta2 %.4g, %.4g V/rad; on their rates %.4g, "
		    "%.4g V s/rad; on the previous volts %.4g, %.4g",
		    i + 1, g->kx[i][0], g->kx[i][1], g->kx[i][g->n / 2], g->kx[i][g->n / 2 + 1],
		    g->ku[i][0], g->ku[i][1]);
		fprintf(f, "\n#     on q (V/m):");
		for (int j = 2; j < g->n / 2; j++)
			fprintf(f, " %.4g", g->kx[i][j]);
		fprintf(f, "\n#     on q rates (V s/m):");
		for (int j = g->n / 2 + 2; j < g->n; j++)
			fprintf(f, " %.4g", g->kx[i][j]);
		fputc('\n', f);
	}
	print_radii(f, "closed-loop pole radii per tick, design model", g->design_radii,
		    g->n_design_radii);
	print_radii(f, "closed-loop pole radii per tick, observer model with the estimator",
		    g->obs_radii, g->n_obs_radii);
	lqg_margins_print(&g->margins, f);
}

/* A gain factor as "x1.15 (+1.2 dB)"; infinity and 0 as "none". */
static void print_gain(FILE *f, double k)
{
	if (k == 0 || isinf(k))
		fprintf(f, "none");
	else
		fprintf(f, "x%.3g (%+.3g dB)", k, 20 * log10(k));
}

void lqg_margins_print(const struct lqg_margins *mg, FILE *f)
{
	if (!mg->valid)
		return;
	fprintf(f, "#   margins at the plant inputs (the whole LQG on the observer model, the loop "
		   "broken at one DAC, the other closed):\n");
	for (int i = 0; i < LQG_NU; i++) {
		const struct lqg_margin *m = &mg->in[i];

		fprintf(f, "#     joint %d: gain down to ", i + 1);
		print_gain(f, m->gm_down);
		fprintf(f, ", up to ");
		print_gain(f, m->gm_up);
		if (isinf(m->pm_deg))
			fprintf(f, "; phase: no crossover");
		else
			fprintf(f, "; phase %.3g deg at %.3g Hz; delay %.3g ticks", m->pm_deg,
				m->pm_hz, m->delay_ticks);
		fprintf(f, "; disk %.3g (gain x%.3g to x%.3g, phase +/-%.3g deg)\n", m->disk_alpha,
			m->disk_gain_lo, m->disk_gain_hi, m->disk_phase_deg);
	}
	fprintf(
	    f, "#     both inputs at once: disk %.3g (gain x%.3g to x%.3g, phase +/-%.3g deg)\n",
	    mg->all.disk_alpha, mg->all.disk_gain_lo, mg->all.disk_gain_hi, mg->all.disk_phase_deg);
}
