/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * dynamics.c - the nonlinear Lagrangian dynamics of the two-link arm,
 * M(pos) acc + c(pos, vel) + K q + D qdot = tau (paper eq. 28), and a
 * fixed-step RK4 integrator.  Init computes every constant; the RT
 * functions only do arithmetic on the struct and the stack.
 *
 * Kinetic energy is that of every mass point, written in the link frames
 * (docs/model.md, "Kinetic energy"): link 1 (eq. 8), the hub-2 mass, the
 * hub-2 rotor at link 2's absolute rate, link 2, the payload (eq. 16).
 * The bias c is the sum over the same points of V^T a_vp, where V is the
 * point's velocity Jacobian and a_vp the velocity-product part of its
 * acceleration: this is Lagrange's equation (26)-(27) without forming
 * derivatives of M.  With m->foreshortening each link also shortens along
 * its axis as it bends (docs/model.md, "Axial foreshortening"): the same
 * sums with the extra rows and accelerations that brings.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "config/errmsg.h"
#include "model/model.h"

#define N_MAX MODEL_N_MAX
/*
 * The per-step functions take the number of modes per link as a
 * parameter and are inlined into model_deriv once for each value it can
 * have, so the compiler unrolls every loop over the modes.
 */
#define HOT static inline __attribute__((always_inline))

HOT double dot(const double *a, const double *b, int n)
{
	double s = 0;
	for (int i = 0; i < n; i++)
		s += a[i] * b[i];
	return s;
}


/* M += alpha u u^T */
static void rank1(double *mm, int n, double alpha, const double *u)
{
	for (int i = 0; i < n; i++) {
		double ai = alpha * u[i];
		if (ai == 0.0)
			continue;
		for (int j = 0; j < n; j++)
			mm[i * n + j] += ai * u[j];
	}
}

/* M += alpha (u v^T + v u^T) */
static void rank2(double *mm, int n, double alpha, const double *u, const double *v)
{
	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++)
			mm[i * n + j] += alpha * (u[i] * v[j] + v[i] * u[j]);
}

HOT double mass_at_hub2(const struct model *m)
{
	return m->hub2_mass_kg + m->link[1].rho_kg_m * m->link[1].l_m + m->payload_mass_kg;
}

enum { MB_CONST, MB_GG, MB_EG, MB_PG, MB_EC, MB_PC };

static void block_setup(struct model *m);

/*
 * The mass matrix is the sum over the arm's mass points of V^T V, V being
 * a point's velocity Jacobian in its link's frame (docs/model.md).  Written
 * out, every term is a constant matrix times a scalar of the pose:
 *
 *   M = Mc + (rho1 q1'Mphi1 q1 + m_h e1^2) E00 + (rho2 q2'Mphi2 q2 + Mp e2^2) g g'
 *       + sigma cos(psi) e1 S(E, g) - sigma sin(psi) S(p, g)
 *       + sin(psi) e1 S(E, c) + cos(psi) S(p, c)
 *
 * with S(u, v) = u v' + v u', E = unit theta1, g = link 2's absolute rate,
 * p = hub 2's velocity along link 1's normal, c = link 2's and the
 * payload's first moment, sigma = rho2 int w2 + Mp e2, psi = theta2 + w1'(l1),
 * m_h everything that rides on hub 2.  mass_basis() builds the constants.
 */
static void mass_basis(struct model *m)
{
	const struct model_link *l1 = &m->link[0], *l2 = &m->link[1];
	int n = m->n, nm = m->n_modes;
	double r1 = l1->rho_kg_m, r2 = l2->rho_kg_m, L1 = l1->l_m, L2 = l2->l_m;
	double mp = m->payload_mass_kg;
	double e[N_MAX] = {0}, g[N_MAX] = {0}, p[N_MAX] = {0}, c[N_MAX] = {0}, h2[N_MAX] = {0},
	       b1[N_MAX] = {0}, b2[N_MAX] = {0}, rot[N_MAX] = {0};
	double *mc = m->mbasis[MB_CONST];

	e[0] = 1;
	g[0] = g[1] = 1;
	p[0] = L1;
	for (int j = 0; j < nm; j++) {
		g[2 + j] = l1->dphi_tip[j];
		p[2 + j] = l1->phi_tip[j];
		b1[2 + j] = l1->int_xphi[j];
		h2[2 + nm + j] = l2->phi_tip[j];
		b2[2 + nm + j] = l2->int_xphi[j];
	}
	for (int i = 0; i < n; i++) {
		c[i] = (r2 * L2 * L2 / 2 + mp * L2) * g[i] + mp * h2[i];
		rot[i] = g[i];
	}
	for (int j = 0; j < nm; j++) {
		c[2 + nm + j] += r2 * l2->int_phi[j];
		rot[2 + nm + j] += l2->dphi_tip[j];
	}
	memset(m->mbasis, 0, sizeof(m->mbasis));
	/* hub 1 (eq. 7) and link 1 (eq. 8) */
	mc[0] = m->hub_inertia_kgm2[0] + r1 * L1 * L1 * L1 / 3;
	rank2(mc, n, r1, e, b1);
	for (int i = 0; i < nm; i++)
		for (int j = 0; j < nm; j++)
			mc[(2 + i) * n + 2 + j] += r1 * l1->mphi[i][j];
	/* all that rides on hub 2, its motion along link 1's normal */
	rank1(mc, n, mass_at_hub2(m), p);
	/* link 2 and the payload about hub 2, and the hub-2 rotor, which
	 * turns at link 2's absolute rate (docs/paper-errata.md, on eq. 7) */
	rank1(mc, n, r2 * L2 * L2 * L2 / 3 + mp * L2 * L2 + m->hub_inertia_kgm2[1], g);
	rank2(mc, n, r2, g, b2);
	rank2(mc, n, mp * L2, g, h2);
	rank1(mc, n, mp, h2);
	for (int i = 0; i < nm; i++)
		for (int j = 0; j < nm; j++)
			mc[(2 + nm + i) * n + 2 + nm + j] += r2 * l2->mphi[i][j];
	/* payload rotary inertia (eq. 16 with J_p for I_P) */
	rank1(mc, n, m->payload_inertia_kgm2, rot);

	rank1(m->mbasis[MB_GG], n, 1, g);
	rank2(m->mbasis[MB_EG], n, 1, e, g);
	rank2(m->mbasis[MB_PG], n, 1, p, g);
	rank2(m->mbasis[MB_EC], n, 1, e, c);
	rank2(m->mbasis[MB_PC], n, 1, p, c);
	memcpy(m->g2, g, sizeof(g));
	memcpy(m->p1, p, sizeof(p));
	memcpy(m->c2, c, sizeof(c));
	m->mb_nnz = 0;
	for (int k = MB_GG; k <= MB_PC; k++)
		for (int i = 0; i < n * n; i++)
			if (m->mbasis[k][i] != 0.0 && i / n >= i % n) {
				m->mb_idx[m->mb_nnz] = (unsigned short)i;
				m->mb_w[m->mb_nnz] = (unsigned char)k;
				m->mb_val[m->mb_nnz] = m->mbasis[k][i];
				m->mb_nnz++;
			}
	block_setup(m);
}

/*
 * The block solve's constants (see struct model).  The structure is
 * checked, not assumed: any pose term in M_bb, or one in M_ab other than
 * (sin psi e1) E c_b' + (cos psi) p c_b', leaves blk false.
 */
static void block_setup(struct model *m)
{
	int n = m->n, na = 2 + m->n_modes, nb = m->n_modes;
	double mbb[MODEL_MODES_MAX * MODEL_MODES_MAX];

	m->blk = false;
	m->na = na;
	m->nb = nb;
	for (int k = MB_GG; k <= MB_PC; k++)
		for (int i = 0; i < n; i++)
			for (int j = na; j < n; j++) {
				double v = m->mbasis[k][i * n + j], want = 0;
				if (i < na && k == MB_EC)
					want = i == 0 ? m->mbasis[MB_EC][0 * n + j] : 0;
				if (i < na && k == MB_PC)
					want = m->p1[i] * m->mbasis[MB_EC][0 * n + j];
				if (fabs(v - want) > 1e-12 * (1 + fabs(want)))
					return;
			}
	for (int j = 0; j < nb; j++)
		m->blk_cb[j] = m->mbasis[MB_EC][0 * n + na + j];
	/* W = M_bb^-1, column by column */
	for (int j = 0; j < nb; j++) {
		double col[MODEL_MODES_MAX] = {0};
		col[j] = 1;
		for (int a = 0; a < nb; a++)
			for (int b = 0; b < nb; b++)
				mbb[a * nb + b] = m->mbasis[MB_CONST][(na + a) * n + na + b];
		if (model_spd_solve(nb, mbb, col))
			return;
		for (int i = 0; i < nb; i++)
			m->blk_wm[i][j] = col[i];
	}
	for (int i = 0; i < na; i++)
		for (int j = 0; j < nb; j++)
			m->blk_c[i][j] = m->mbasis[MB_CONST][i * n + na + j];
	for (int i = 0; i < nb; i++) {
		m->blk_gv[i] = 0;
		for (int k = 0; k < nb; k++)
			m->blk_gv[i] += m->blk_wm[i][k] * m->blk_cb[k];
		for (int j = 0; j < na; j++) {
			m->blk_gm[i][j] = 0;
			for (int k = 0; k < nb; k++)
				m->blk_gm[i][j] += m->blk_wm[i][k] * m->blk_c[j][k];
		}
	}
	m->blk_gamma = 0;
	for (int k = 0; k < nb; k++)
		m->blk_gamma += m->blk_cb[k] * m->blk_gv[k];
	for (int i = 0; i < na; i++) {
		m->blk_y[i] = 0;
		for (int k = 0; k < nb; k++)
			m->blk_y[i] += m->blk_c[i][k] * m->blk_gv[k];
		for (int j = 0; j < na; j++) {
			double f = 0;
			for (int k = 0; k < nb; k++)
				f += m->blk_c[i][k] * m->blk_gm[k][j];
			m->blk_s0[i * na + j] = m->mbasis[MB_CONST][i * n + j] - f;
		}
	}
	m->blk_nnz = 0;
	for (int k = MB_GG; k <= MB_PC; k++)
		for (int i = 0; i < na; i++)
			for (int j = 0; j <= i; j++)
				if (m->mbasis[k][i * n + j] != 0.0) {
					m->blk_idx[m->blk_nnz] = (unsigned short)(i * na + j);
					m->blk_w[m->blk_nnz] = (unsigned char)k;
					m->blk_val[m->blk_nnz] = m->mbasis[k][i * n + j];
					m->blk_nnz++;
				}
	m->blk = true;
}

#define NM MODEL_MODES_MAX

/*
 * One link's foreshortening at the pose (docs/model.md, "Axial
 * foreshortening"): h = H(x) q, u = -1/2 q'h, every integral over the
 * link's mass dm (struct model_fs).
 */
struct pose_fs {
	double a[NM][NM];      /* int w H */
	double bm[NM][NM];     /* int phi h' */
	double tqt[NM][NM][NM]; /* [j][b][k]: int h_j H_kb */
	double psi[NM][NM];    /* int h h' */
	double psiq[NM];       /* psi q */
	double gq[NM];	       /* G q, G = int x H */
	double v[NM];	       /* int (w h + u phi) = a q - bm q / 2 */
	double xu, uu;	       /* int x u, int u^2 */
	double k[NM];	       /* link 1: H(l1) q1; link 2: int H q2 */
	double u;	       /* link 1: u1(l1); link 2: int u2 */
};

/* The pose's scalars: tip deflections and slopes, the joint-2 frame angle. */
struct pose {
	double e1, cs, sn, a2, e2, qm1, qm2;
	double mq1[MODEL_MODES_MAX], mq2[MODEL_MODES_MAX]; /* Mphi q */
	/* m->foreshortening: fs[] is set */
	bool has_fs;
	struct pose_fs fs[2];
};

/*
 * Two doubles at a time (SSE2, which every x86-64 has; GCC's generic
 * vectors elsewhere): each lane does what the scalar code did, in the
 * same order, so the results are the same to the bit.  Only sums that
 * are independent go side by side; no sum is split or reordered.
 */
typedef double v2d __attribute__((vector_size(16)));

HOT v2d ld2(const double *p)
{
	v2d v;

	memcpy(&v, p, sizeof(v));
	return v;
}

HOT void st2(double *p, v2d v)
{
	memcpy(p, &v, sizeof(v));
}

HOT v2d splat(double x)
{
	return (v2d){x, x};
}

HOT void pose_fs_of(const struct model_fs *f, int n, const double *q, bool at_tip,
		    struct pose_fs *p)
{
	const double(*kk)[NM] = at_tip ? f->tip : f->bar;
	/* lanes in pairs: for an odd n the last lane reads the zeros past the
	 * modes (model_fs is zeroed at init), and what it makes is never read */
	int nv = (n + 1) & ~1;
	double qq[NM]; /* q in locals: p may alias q as far as the compiler knows */

	for (int i = 0; i < n; i++)
		qq[i] = q[i];
	p->xu = p->uu = p->u = 0;
	for (int j = 0; j < n; j++) {
		/* a[j][b] = sum_i q_i t3[i][j][b], bm[j][b] = sum_i t3[j][b][i] q_i */
		for (int b = 0; b < nv; b += 2) {
			v2d a = {0, 0}, bm = {0, 0};

			for (int i = 0; i < n; i++) {
				a += splat(qq[i]) * ld2(&f->t3[i][j][b]);
				bm += ld2(&f->t3t[j][i][b]) * splat(qq[i]);
			}
			st2(&p->a[j][b], a);
			st2(&p->bm[j][b], bm);
		}
		/* tqt[j][b][k] = tq[j][k][b] = sum_i q_i t4[j][i][k][b] */
		for (int b = 0; b < n; b++)
			for (int k = 0; k < nv; k += 2) {
				v2d t = {0, 0};

				for (int i = 0; i < n; i++)
					t += splat(qq[i]) * ld2(&f->t4t[j][i][b][k]);
				st2(&p->tqt[j][b][k], t);
			}
	}
	if (n & 1) {
		/* the row past the modes, which pairs of rows read (and drop) */
		memset(p->bm[n], 0, sizeof(p->bm[n]));
		memset(p->tqt[n], 0, sizeof(p->tqt[n]));
		p->k[n] = p->gq[n] = p->psiq[n] = 0;
	}
	for (int j = 0; j < n; j++) {
		double gq = 0, k = 0, v = 0, psiq = 0;

		/* psi[j][b] = sum_i tq[j][b][i] q_i */
		for (int b = 0; b < nv; b += 2) {
			v2d psi = {0, 0};

			for (int i = 0; i < n; i++)
				psi += ld2(&p->tqt[j][i][b]) * splat(qq[i]);
			st2(&p->psi[j][b], psi);
		}
		for (int b = 0; b < n; b++) {
			psiq += p->psi[j][b] * qq[b];
			gq += f->g[j][b] * qq[b];
			k += kk[j][b] * qq[b];
			v += (p->a[j][b] - 0.5 * p->bm[j][b]) * qq[b];
		}
		p->psiq[j] = psiq;
		p->gq[j] = gq;
		p->k[j] = k;
		p->v[j] = v;
		p->xu -= 0.5 * qq[j] * gq;
		p->uu += 0.25 * qq[j] * psiq;
		p->u -= 0.5 * qq[j] * k;
	}
}

HOT void pose_of(const struct model *m, int nm, const double *pos, struct pose *p)
{
	const struct model_link *l1 = &m->link[0], *l2 = &m->link[1];
	const double *q1 = pos + 2, *q2 = pos + 2 + nm;
	double psi = pos[1] + dot(l1->dphi_tip, q1, nm); /* eq. (2): tip slope */

	p->e1 = dot(l1->phi_tip, q1, nm);
	p->cs = cos(psi);
	p->sn = sin(psi);
	p->a2 = dot(l2->int_phi, q2, nm);
	p->e2 = dot(l2->phi_tip, q2, nm);
	p->qm1 = p->qm2 = 0;
	for (int i = 0; i < nm; i++) {
		p->mq1[i] = p->mq2[i] = 0;
		for (int j = 0; j < nm; j++) {
			p->mq1[i] += l1->mphi[i][j] * q1[j];
			p->mq2[i] += l2->mphi[i][j] * q2[j];
		}
		p->qm1 += p->mq1[i] * q1[i];
		p->qm2 += p->mq2[i] * q2[i];
	}
	p->has_fs = m->foreshortening;
	if (p->has_fs) {
		pose_fs_of(&m->fs[0], nm, q1, true, &p->fs[0]);
		pose_fs_of(&m->fs[1], nm, q2, false, &p->fs[1]);
	}
}

/* The weights of mass_basis()'s matrices at pose @p. */
HOT void pose_weights(const struct model *m, const struct pose *p, double *w)
{
	double sigma = m->link[1].rho_kg_m * p->a2 + m->payload_mass_kg * p->e2;

	w[MB_CONST] = 1;
	w[MB_GG] = m->link[1].rho_kg_m * p->qm2 + m->payload_mass_kg * p->e2 * p->e2;
	w[MB_EG] = sigma * p->cs * p->e1;
	w[MB_PG] = -sigma * p->sn;
	w[MB_EC] = p->sn * p->e1;
	w[MB_PC] = p->cs;
}

/*
 * M with foreshortening (docs/model.md, "Axial foreshortening"), lower
 * triangle.  The first-order terms of mass_basis() are written as pairs
 * S(u, v) = u v' + v u' on the same vectors E (unit theta1), g, p and c,
 * and foreshortening adds its own, with k1 = H1(l1) q1 and k2 = int H2 q2
 * in their links' slots:
 *
 *   M = Mc + S(E, Z) + S(g, Y) + S(p, cos(psi) c) - S(k1, FX) - S(k2, P2x)
 *        + Psi1 + Psi2
 *
 * FX, FY: what hub 2's extra rows (-k1 along link 1, U1 E across it)
 * pair with: its mass, and link 2's first moment turned into link 1's
 * frame; P2x, P2y: hub 2's first-order rows turned into link 2's frame;
 * Z = U1 FY + v1 + (xu1 + uu1/2) E + the first order's E terms,
 * Y = Su2 P2y + v2 + (xu2 + uu2/2) g + the first order's g terms.
 */
HOT void fs_mass(const struct model *m, int nm, const struct pose *p, double *mm)
{
	const struct pose_fs *f1 = &p->fs[0], *f2 = &p->fs[1];
	int n = 2 + 2 * nm, s1 = 2, s2 = 2 + nm;
	const double *g = m->g2, *pv = m->p1, *cv = m->c2;
	double mh = mass_at_hub2(m), cs = p->cs, sn = p->sn, e1 = p->e1;
	double sigma = m->link[1].rho_kg_m * p->a2 + m->payload_mass_kg * p->e2;
	double fx[N_MAX], z[N_MAX], y[N_MAX], p2x[N_MAX], w[6];
	/* E, and k1 = H1(l1) q1 and k2 = int H2 q2 in their links' slots, zero elsewhere */
	double ev[N_MAX] = {1}, k1[N_MAX] = {0}, k2[N_MAX] = {0};
	/* the first order's weights: E E' and g g' as S(E, E/2), S(g, g/2) */
	double we = 0.5 * (m->link[0].rho_kg_m * p->qm1 + mh * e1 * e1);

	pose_weights(m, p, w);
	memcpy(mm, m->mbasis[MB_CONST], sizeof(double) * (size_t)(n * n));
	for (int j = 0; j < nm; j++) {
		k1[s1 + j] = f1->k[j];
		k2[s2 + j] = f2->k[j];
	}
	/* g and p are zero on link 2's modes; n is even, so rows go in pairs */
	for (int i = 0; i < n; i += 2) {
		v2d e = ld2(&ev[i]), gi = ld2(&g[i]), pi = ld2(&pv[i]), ci = ld2(&cv[i]);
		v2d mrx = splat(-sigma) * gi - ld2(&k2[i]), mry = ci + splat(f2->u) * gi;

		st2(&fx[i], splat(mh) * (splat(-e1) * e - splat(0.5) * ld2(&k1[i])) +
				splat(cs) * mrx - splat(sn) * mry);
		/* FY = mh (p + U1 E / 2) + sn Mrx + cs Mry, only in Z */
		st2(&z[i], splat(f1->u) * (splat(mh) * (pi + splat(0.5 * f1->u) * e) +
					   splat(sn) * mrx + splat(cs) * mry) +
			       splat(f1->xu + 0.5 * f1->uu + we) * e + splat(w[MB_EG]) * gi +
			       splat(w[MB_EC]) * ci);
		st2(&p2x[i], splat(-cs * e1) * e + splat(sn) * pi);
		st2(&y[i], splat(f2->u) * (splat(sn * e1) * e + splat(cs) * pi) +
			       splat(f2->xu + 0.5 * f2->uu + 0.5 * w[MB_GG]) * gi +
			       splat(w[MB_PG]) * pi);
	}
	for (int j = 0; j < nm; j++) {
		z[s1 + j] += f1->v[j];
		y[s2 + j] += f2->v[j];
	}
	for (int i = 0; i < n; i++)
		mm[i * n] += i ? z[i] : 2 * z[i];
	/*
	 * The lower triangle, two columns at a time: where a row's last pair
	 * reaches past the diagonal, the extra entry is in the upper
	 * triangle, which nothing reads (model_mass copies the lower one
	 * over it).  Hubs and link 1:
	 */
	for (int i = 0; i < s2; i++) {
		v2d gi = splat(g[i]), yi = splat(y[i]), pi = splat(pv[i]), ci = splat(cv[i]);

		for (int j = 0; j <= i; j += 2)
			st2(&mm[i * n + j],
			    ld2(&mm[i * n + j]) +
				(gi * ld2(&y[j]) + yi * ld2(&g[j]) +
				 splat(w[MB_PC]) * (pi * ld2(&cv[j]) + ci * ld2(&pv[j]))));
	}
	for (int i = s1; i < s2; i++) {
		v2d ki = splat(k1[i]), fi = splat(fx[i]);

		st2(&mm[i * n], ld2(&mm[i * n]) - ki * ld2(&fx[0]));
		for (int j = s1; j <= i; j += 2)
			st2(&mm[i * n + j],
			    ld2(&mm[i * n + j]) - (ki * ld2(&fx[j]) + fi * ld2(&k1[j])));
	}
	/* link 2 against the rest; an odd count of link 1's modes ends on one column */
	for (int i = s2; i < n; i++) {
		v2d yi = splat(y[i]), wc = splat(w[MB_PC] * cv[i]), ki = splat(k2[i]),
		    fi = splat(fx[i]);
		int j;

		st2(&mm[i * n],
		    ld2(&mm[i * n]) + (yi * ld2(&g[0]) + wc * ld2(&pv[0]) - ki * ld2(&p2x[0])));
		for (j = s1; j + 1 < s2; j += 2)
			st2(&mm[i * n + j],
			    ld2(&mm[i * n + j]) + (yi * ld2(&g[j]) + wc * ld2(&pv[j]) -
						   ki * ld2(&p2x[j]) - fi * ld2(&k1[j])));
		if (j < s2)
			mm[i * n + j] +=
			    y[i] * g[j] + w[MB_PC] * cv[i] * pv[j] - k2[i] * p2x[j] - fx[i] * k1[j];
	}
	/* the links' own blocks: no pair reaches past the diagonal here, where
	 * the last row's would be past the matrix */
	for (int i = 0; i < nm; i++) {
		int j;

		for (j = 0; j + 1 <= i; j += 2) {
			st2(&mm[(s1 + i) * n + s1 + j],
			    ld2(&mm[(s1 + i) * n + s1 + j]) + ld2(&f1->psi[i][j]));
			st2(&mm[(s2 + i) * n + s2 + j],
			    ld2(&mm[(s2 + i) * n + s2 + j]) + ld2(&f2->psi[i][j]));
		}
		if (j == i) {
			mm[(s1 + i) * n + s1 + j] += f1->psi[i][j];
			mm[(s2 + i) * n + s2 + j] += f2->psi[i][j];
		}
	}
}

/*
 * M = constant part, then the sparse pose-dependent terms (mass_basis).
 * Only the lower triangle and diagonal are formed: all the solver reads.
 */
HOT void mass_of_pose(const struct model *m, int nm, const struct pose *p, double *mm)
{
	int n = 2 + 2 * nm;
	double w[6];

	if (p->has_fs) {
		fs_mass(m, nm, p, mm);
		return;
	}
	pose_weights(m, p, w);
	memcpy(mm, m->mbasis[MB_CONST], sizeof(double) * (size_t)(n * n));
	for (int i = 0; i < m->mb_nnz; i++)
		mm[m->mb_idx[i]] += w[m->mb_w[i]] * m->mb_val[i];
	mm[0] += m->link[0].rho_kg_m * p->qm1 + mass_at_hub2(m) * p->e1 * p->e1;
}

void model_mass(const struct model *m, const double *pos, double *mm)
{
	struct pose p;
	int n = m->n;

	pose_of(m, m->n_modes, pos, &p);
	mass_of_pose(m, m->n_modes, &p, mm);
	for (int i = 0; i < n; i++)
		for (int j = i + 1; j < n; j++)
			mm[i * n + j] = mm[j * n + i];
}

/*
 * The velocity-product forces: sum over the mass points of V^T a_vp, a_vp
 * being the part of the point's acceleration that is quadratic in the
 * rates (centripetal and Coriolis in the rotating link frames).
 */
HOT void bias_of_pose(const struct model *m, int nm, const struct pose *p, const double *vel,
		      double *c)
{
	const struct model_link *l1 = &m->link[0], *l2 = &m->link[1];
	int n = 2 + 2 * nm;
	const double *v1 = vel + 2, *v2 = vel + 2 + nm;
	double r1 = l1->rho_kg_m, r2 = l2->rho_kg_m, L1 = l1->l_m, L2 = l2->l_m;
	double mp = m->payload_mass_kg, mh = mass_at_hub2(m);
	double w1 = vel[0], w2 = dot(m->g2, vel, n);
	double e1d = dot(l1->phi_tip, v1, nm), a2d = dot(l2->int_phi, v2, nm);
	double e2d = dot(l2->phi_tip, v2, nm), qmv1 = dot(p->mq1, v1, nm),
	       qmv2 = dot(p->mq2, v2, nm);
	/* hub 2's velocity-product acceleration, link 1's frame */
	double ap0 = -w1 * w1 * L1 - 2 * w1 * e1d, ap1 = -w1 * w1 * p->e1;
	/* link 2 and payload relative to hub 2, summed, in link 2's frame */
	double l2x = r2 * (-w2 * w2 * L2 * L2 / 2 - 2 * w2 * a2d) +
		     mp * (-w2 * w2 * L2 - 2 * w2 * e2d);
	double l2y = -w2 * w2 * (r2 * p->a2 + mp * p->e2);
	const struct pose_fs *f1 = &p->fs[0], *f2 = &p->fs[1];

	if (p->has_fs) {
		/* hub 2 moves in by u1(l1), link 2's mass by u2: their second
		 * derivatives' velocity products (docs/model.md) */
		double qkq = 0, qhq = 0, u1d = -dot(f1->k, v1, nm), su2d = -dot(f2->k, v2, nm);
		for (int i = 0; i < nm; i++)
			for (int j = 0; j < nm; j++) {
				qkq += v1[i] * m->fs[0].tip[i][j] * v1[j];
				qhq += v2[i] * m->fs[1].bar[i][j] * v2[j];
			}
		ap0 += -qkq - w1 * w1 * f1->u;
		ap1 += 2 * w1 * u1d;
		l2x += -qhq - w2 * w2 * f2->u;
		l2y += 2 * w2 * su2d;
	}
	/* and hub 2's in link 2's frame */
	double qa0 = p->cs * ap0 + p->sn * ap1, qa1 = -p->sn * ap0 + p->cs * ap1;
	double gterm = r2 * (-qa0 * p->a2 + qa1 * L2 * L2 / 2 + 2 * w2 * qmv2) +
		       mp * (-p->e2 * qa0 + L2 * qa1 + 2 * w2 * p->e2 * e2d);
	/* coefficients of unit theta1 and of p: hub 2's Jacobian rows in
	 * link 1's frame are (-e1 E) and p, in link 2's frame rotated by psi */
	double ce = -mh * p->e1 * ap0 + p->e1 * (-p->cs * l2x + p->sn * l2y) + 2 * r1 * w1 * qmv1;
	double cp = mh * ap1 + p->sn * l2x + p->cs * l2y;
	double fx = 0;

	if (p->has_fs) {
		/* what acts along link 1 at hub 2: its mass's and link 2's */
		fx = mh * ap0 + p->cs * l2x - p->sn * l2y;
		/* the extra rows: hub 2's U1 E across link 1, link 2's first
		 * moment Su2 g across itself (the -k1, -k2 rows along the links
		 * follow below); then each link's own terms in its frame, at
		 * its frame's rate */
		ce += f1->u * cp;
		gterm += f2->u * qa1;
		for (int f = 0; f < 2; f++) {
			const struct pose_fs *fl = &p->fs[f];
			const double *v = f ? v2 : v1;
			double w = f ? w2 : w1, s = 0;

			for (int i = 0; i < nm; i++) {
				double av = 0;
				for (int j = 0; j < nm; j++)
					av += fl->a[i][j] * v[j];
				s += v[i] * av + 2 * w * (0.5 * fl->psiq[i] - fl->gq[i]) * v[i];
			}
			if (f)
				gterm += s;
			else
				ce += s;
		}
	}
	for (int i = 0; i < n; i++)
		c[i] = cp * m->p1[i] + gterm * m->g2[i];
	c[0] += ce;
	for (int j = 0; j < nm; j++) {
		c[2 + j] += -r1 * w1 * w1 * p->mq1[j];
		c[2 + nm + j] += r2 * (l2->int_phi[j] * qa1 - w2 * w2 * p->mq2[j]) +
				 mp * l2->phi_tip[j] * (qa1 - w2 * w2 * p->e2);
	}
	if (p->has_fs) {
		for (int f = 0; f < 2; f++) {
			const struct pose_fs *fl = &p->fs[f];
			const double *v = f ? v2 : v1;
			double w = f ? w2 : w1, along = f ? qa0 : fx, *cq = c + 2 + f * nm;
			double t[NM]; /* pairs of modes: an odd count's last lane is not kept */

			for (int j = 0; j < nm; j += 2) {
				v2d pd = {0, 0}, gy = {0, 0};
				for (int k = 0; k < nm; k++) {
					v2d vk = splat(v[k]);

					for (int b = 0; b < nm; b++)
						pd +=
						    (v2d){fl->tqt[j][b][k], fl->tqt[j + 1][b][k]} *
						    vk * splat(v[b]);
					gy += (ld2(&fl->bm[k][j]) -
					       (v2d){fl->bm[j][k], fl->bm[j + 1][k]}) *
					      vk;
				}
				st2(&t[j], -ld2(&fl->k[j]) * splat(along) + pd + splat(2 * w) * gy +
					       splat(w * w) * (ld2(&fl->gq[j]) -
							       splat(0.5) * ld2(&fl->psiq[j])));
			}
			for (int j = 0; j < nm; j++)
				cq[j] += t[j];
		}
	}
}

void model_bias(const struct model *m, const double *pos, const double *vel, double *c)
{
	struct pose p;

	pose_of(m, m->n_modes, pos, &p);
	bias_of_pose(m, m->n_modes, &p, vel, c);
}

HOT void drive_forces(const struct model *m, int n, const double *x, const double volts[2],
		      double *tau)
{
	const double *vel = x + n;

	for (int i = 0; i < n; i++)
		tau[i] = 0;
	for (int j = 0; j < 2; j++) {
		const struct model_drive *d = &m->drive[j];
		double w = vel[j]; /* joint 2: rotor relative to its stator on link 1 */

		tau[j] = d->gain_Nm_per_V * volts[j] -
			 (d->viscous_Nms_per_rad + d->gain_Nm_per_V * d->back_emf_Vs_per_rad) * w;
		if (d->coulomb_Nm > 0)
			tau[j] -= d->coulomb_Nm * tanh(w / m->coulomb_smoothing_rad_per_s);
	}
}

/*
 * The body is written once and inlined with a constant n for each size the
 * model can have, and every loop is unrolled (N_MAX = 10 at most): at
 * -O2 GCC peels only innermost loops by itself, and the factorisation is
 * a chain of dependent rows, so the loop overhead is on its critical path
 * (unrolled: 2.5 against 3.0 us per observer step with foreshortening).
 */
#ifdef __clang__
/* clang (the libFuzzer build) unrolls what pays by itself; forced to, with
 * the fuzzer's and ASan's instrumentation, one compile took minutes */
#define UNROLL
#else
#define UNROLL _Pragma("GCC unroll 10")
#endif

static inline __attribute__((always_inline)) int ldlt_solve(int n, double *a, double *b)
{
	/* a = L D L^T: unit L below the diagonal, 1/d on it.  No square
	 * roots and one division per row, which matters at 20 solves a tick. */
	double d[N_MAX];

UNROLL
	for (int j = 0; j < n; j++) {
		double v[N_MAX], dj = a[j * n + j], inv;

UNROLL
		for (int k = 0; k < j; k++) {
			v[k] = a[j * n + k] * d[k]; /* L_jk d_k */
			dj -= a[j * n + k] * v[k];
		}
		if (!(dj > 0))
			return -EDOM;
		d[j] = dj;
		inv = 1.0 / dj;
		a[j * n + j] = inv;
		/* the column below the diagonal: for the larger models two rows at
		 * a time (each row's sum in its order, as one row alone would;
		 * measured, it speeds a 10 x 10 solve and slows a 6 x 6 one) */
		if (n >= 8) {
			int i = j + 1;
			UNROLL
			for (; i + 1 < n; i += 2) {
				v2d s = {a[i * n + j], a[(i + 1) * n + j]};
				UNROLL
				for (int k = 0; k < j; k++)
					s -= (v2d){a[i * n + k], a[(i + 1) * n + k]} * splat(v[k]);
				s *= splat(inv);
				a[i * n + j] = s[0];
				a[(i + 1) * n + j] = s[1];
			}
			if (i < n) {
				double s = a[i * n + j];
				UNROLL
				for (int k = 0; k < j; k++)
					s -= a[i * n + k] * v[k];
				a[i * n + j] = s * inv;
			}
			continue;
		}
UNROLL
		for (int i = j + 1; i < n; i++) {
			double s = a[i * n + j];
UNROLL
			for (int k = 0; k < j; k++)
				s -= a[i * n + k] * v[k];
			a[i * n + j] = s * inv;
		}
	}
UNROLL
	for (int i = 0; i < n; i++) {
		double s = b[i];
UNROLL
		for (int k = 0; k < i; k++)
			s -= a[i * n + k] * b[k];
		b[i] = s;
	}
UNROLL
	for (int i = 0; i < n; i++)
		b[i] *= a[i * n + i];
UNROLL
	for (int i = n - 1; i >= 0; i--) {
		double s = b[i];
UNROLL
		for (int k = i + 1; k < n; k++)
			s -= a[k * n + i] * b[k];
		b[i] = s;
	}
	return 0;
}

int model_spd_solve(int n, double *a, double *b)
{
	switch (n) {
	case 4:
		return ldlt_solve(4, a, b);
	case 6:
		return ldlt_solve(6, a, b);
	case 8:
		return ldlt_solve(8, a, b);
	case 10:
		return ldlt_solve(10, a, b);
	default:
		return ldlt_solve(n, a, b);
	}
}

/*
 * Solve M(pose) x = r in place by the Schur complement on the a-block:
 * S = M_aa - M_ab W M_ba, S x_a = r_a - M_ab W r_b, x_b = W (r_b - M_ba x_a),
 * with M_ab = C + u c_b' (struct model, block_setup).  Context: RT.
 */
HOT int block_solve(const struct model *m, int nm, const struct pose *p, double *r)
{
	int na = 2 + nm, nb = nm;
	double w[6], sm[MODEL_N_MAX * MODEL_N_MAX], u[MODEL_N_MAX] = {0}, z[MODEL_MODES_MAX], cz = 0,
	       ux = 0;
	const double *rb = r + na;

	pose_weights(m, p, w);
	memcpy(sm, m->blk_s0, sizeof(double) * (size_t)(na * na));
	for (int i = 0; i < m->blk_nnz; i++)
		sm[m->blk_idx[i]] += w[m->blk_w[i]] * m->blk_val[i];
	sm[0] += m->link[0].rho_kg_m * p->qm1 + mass_at_hub2(m) * p->e1 * p->e1;
	for (int i = 0; i < na; i++)
		u[i] = w[MB_PC] * m->p1[i];
	u[0] += w[MB_EC];
	for (int i = 0; i < na; i++)
		for (int j = 0; j <= i; j++)
			sm[i * na + j] -= u[i] * m->blk_y[j] + m->blk_y[i] * u[j] +
					  m->blk_gamma * u[i] * u[j];
	for (int i = 0; i < nb; i++) {
		z[i] = 0;
		for (int k = 0; k < nb; k++)
			z[i] += m->blk_wm[i][k] * rb[k];
		cz += m->blk_cb[i] * z[i];
	}
	for (int i = 0; i < na; i++) {
		double f = 0;
		for (int k = 0; k < nb; k++)
			f += m->blk_c[i][k] * z[k];
		r[i] -= f + u[i] * cz;
	}
	if (ldlt_solve(na, sm, r))
		return -EDOM;
	for (int i = 0; i < na; i++)
		ux += u[i] * r[i];
	for (int i = 0; i < nb; i++) {
		double f = 0;
		for (int j = 0; j < na; j++)
			f += m->blk_gm[i][j] * r[j];
		r[na + i] = z[i] - f - m->blk_gv[i] * ux;
	}
	return 0;
}

HOT int deriv_of(const struct model *m, int nm, const double *x, const double volts[2],
		 double *xdot)
{
	int n = 2 + 2 * nm;
	const double *pos = x, *vel = x + n;
	double mm[N_MAX * N_MAX], c[N_MAX], rhs[N_MAX];

	struct pose p;

	pose_of(m, nm, pos, &p);
	bias_of_pose(m, nm, &p, vel, c);
	drive_forces(m, n, x, volts, rhs);
	/* K acts on the modes only; modal D also couples the hubs (linear.c);
	 * two rows at a time (n is even) */
	for (int i = 0; i < n; i += 2) {
		v2d f = {0, 0};
		for (int j = 2; j < n; j++)
			f += (v2d){m->kmat[i][j], m->kmat[i + 1][j]} * splat(pos[j]);
		for (int j = 0; j < n; j++)
			f += (v2d){m->dmat[i][j], m->dmat[i + 1][j]} * splat(vel[j]);
		st2(&rhs[i], ld2(&rhs[i]) - f);
	}
	for (int i = 0; i < n; i++)
		rhs[i] -= c[i];
	if (m->blk) {
		if (block_solve(m, nm, &p, rhs))
			return -EDOM;
	} else {
		mass_of_pose(m, nm, &p, mm);
		if (ldlt_solve(n, mm, rhs))
			return -EDOM;
	}
	memcpy(xdot, vel, sizeof(double) * (size_t)n);
	memcpy(xdot + n, rhs, sizeof(double) * (size_t)n);
	return 0;
}

_Static_assert(MODEL_MODES_MAX == 4, "model_deriv has a case for each size");

int model_deriv(const struct model *m, const double *x, const double volts[2], double *xdot)
{
	switch (m->n_modes) {
	case 1:
		return deriv_of(m, 1, x, volts, xdot);
	case 2:
		return deriv_of(m, 2, x, volts, xdot);
	case 3:
		return deriv_of(m, 3, x, volts, xdot);
	default:
		return deriv_of(m, MODEL_MODES_MAX, x, volts, xdot);
	}
}

int model_step(struct model *m, const double volts[2])
{
	int nx = 2 * m->n;
	double h = m->h_s, k1[MODEL_X_MAX], k2[MODEL_X_MAX], k3[MODEL_X_MAX], k4[MODEL_X_MAX],
	       tmp[MODEL_X_MAX];

	for (int s = 0; s < m->substeps; s++) {
		int bad = model_deriv(m, m->x, volts, k1);
		for (int i = 0; i < nx; i++)
			tmp[i] = m->x[i] + 0.5 * h * k1[i];
		bad |= model_deriv(m, tmp, volts, k2);
		for (int i = 0; i < nx; i++)
			tmp[i] = m->x[i] + 0.5 * h * k2[i];
		bad |= model_deriv(m, tmp, volts, k3);
		for (int i = 0; i < nx; i++)
			tmp[i] = m->x[i] + h * k3[i];
		bad |= model_deriv(m, tmp, volts, k4);
		if (bad)
			return -EDOM;
		for (int i = 0; i < nx; i++)
			m->x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
	}
	m->t_s += m->period_s;
	for (int i = 0; i < nx; i++)
		if (!isfinite(m->x[i]))
			return -EDOM;
	return 0;
}

void model_outputs(const struct model *m, const double *x, struct model_out *o)
{
	int nm = m->n_modes;

	for (int j = 0; j < 2; j++) {
		const struct model_link *lk = &m->link[j];
		const double *q = x + 2 + j * nm;

		o->theta_rad[j] = x[j];
		o->omega_rad_s[j] = x[m->n + j];
		o->gauge_defl_m[j] = dot(lk->phi_gauge, q, nm);
		o->gauge_strain[j] = lk->half_thickness_m * dot(lk->ddphi_gauge, q, nm);
		o->tip_defl_m[j] = dot(lk->phi_tip, q, nm);
	}
}

double model_energy(const struct model *m, const double *x)
{
	int n = m->n;
	double mm[N_MAX * N_MAX], e = 0;

	model_mass(m, x, mm);
	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++)
			e += 0.5 * x[n + i] * mm[i * n + j] * x[n + j] +
			     0.5 * x[i] * m->kmat[i][j] * x[j];
	return e;
}

void model_reset(struct model *m, double theta2_rad)
{
	memset(m->x, 0, sizeof(m->x));
	m->x[1] = theta2_rad;
	m->t_s = 0;
}

/*
 * RK4 is stable for omega h < 2.785 on the imaginary axis.  Refuse a step
 * that the fastest coupled mode would blow up (with a margin), and with
 * substeps = 0 pick the fewest that keep omega_max h <= 1, where RK4's
 * amplitude error is below 0.7 % per step even for that mode.
 */
#define RK4_STABLE_WH 2.5
#define RK4_AUTO_WH 1.0

int model_set_substeps(struct model *m, int substeps, char *err, size_t errlen)
{
	double hz[2 * MODEL_MODES_MAX], wmax;
	int k = model_coupled_hz(m, 0.0, hz);

	if (k == -ENOMEM) {
		errmsg(err, errlen, "model: out of memory for the eigenfrequencies");
		return k;
	}
	if (k <= 0) {
		errmsg(err, errlen, "model: eigenfrequencies could not be computed");
		return -EDOM;
	}
	wmax = 2 * M_PI * hz[k - 1];
	if (substeps <= 0)
		substeps = (int)ceil(wmax * m->period_s / RK4_AUTO_WH);
	if (substeps < 1)
		substeps = 1;
	if (wmax * m->period_s / substeps > RK4_STABLE_WH) {
		errmsg(err, errlen,
		       "model: %d RK4 substeps of a %.3g ms period are unstable for the "
		       "%.1f Hz coupled mode (omega h = %.2f > %.1f); use at least %d, or 0 "
		       "to choose automatically",
		       substeps, m->period_s * 1e3, hz[k - 1], wmax * m->period_s / substeps,
		       RK4_STABLE_WH, (int)ceil(wmax * m->period_s / RK4_STABLE_WH));
		return -EINVAL;
	}
	m->substeps = substeps;
	m->h_s = m->period_s / substeps;
	model_reset(m, 0.0);
	return 0;
}

int model_init(struct model *m, const struct cfg_rig *rig, const struct cfg_model *mc,
	       double period_s, char *err, size_t errlen)
{
	const struct cfg_link *c1 = &rig->links[0], *c2 = &rig->links[1];
	int nm = mc->modes_per_link, ret;
	double mp = rig->payload_mass_kg, jp = rig->payload_inertia_kgm2;
	/* tip loads that shape the assumed modes, eqs. (24)-(25); J_o2 is link
	 * 2's own inertia about joint 2, m2 l2^2 / 3 (docs/model.md) */
	double ml1 = c2->mass_kg + rig->hub2_mass_kg + mp;
	double jl1 = c2->mass_kg * c2->length_m * c2->length_m / 3 + c2->hub_inertia_kgm2 + jp +
		     mp * c2->length_m * c2->length_m;

	memset(m, 0, sizeof(*m));
	if (nm < 1 || nm > MODEL_MODES_MAX || !(period_s > 0) || mc->substeps < 0) {
		errmsg(err, errlen, "model: bad modes (%d), period or substeps", nm);
		return -EINVAL;
	}
	m->n_modes = nm;
	m->n = 2 + 2 * nm;
	ret = model_link_modes(&m->link[0], nm, c1->length_m, c1->mass_kg,
			       c1->flexural_rigidity_Nm2, ml1, jl1, c1->gauge_position_m,
			       c1->thickness_m);
	if (!ret)
		ret = model_link_modes(&m->link[1], nm, c2->length_m, c2->mass_kg,
				       c2->flexural_rigidity_Nm2, mp, jp, c2->gauge_position_m,
				       c2->thickness_m);
	if (ret) {
		if (ret == -ENOMEM)
			errmsg(err, errlen, "model: out of memory for the mode shapes");
		else
			errmsg(err, errlen, "model: no %d roots of the frequency equation (22)",
			       nm);
		return ret;
	}
	for (int j = 0; j < 2; j++) {
		m->hub_inertia_kgm2[j] = rig->links[j].hub_inertia_kgm2;
		m->drive[j].gain_Nm_per_V = rig->drive[j].gain_Nm_per_V;
		m->drive[j].viscous_Nms_per_rad = rig->drive[j].viscous_Nms_per_rad;
		m->drive[j].coulomb_Nm = rig->drive[j].coulomb_Nm;
		m->drive[j].back_emf_Vs_per_rad = rig->drive[j].back_emf_Vs_per_rad;
	}
	m->hub2_mass_kg = rig->hub2_mass_kg;
	m->payload_mass_kg = mp;
	m->payload_inertia_kgm2 = jp;
	m->coulomb_smoothing_rad_per_s = mc->coulomb_smoothing_rad_per_s > 0
						 ? mc->coulomb_smoothing_rad_per_s
						 : 0.01;
	for (int j = 0; j < 2; j++) {
		const struct model_link *lk = &m->link[j];
		int o = 2 + j * nm;

		for (int a = 0; a < nm; a++) {
			if (mc->stiffness == CFG_STIFFNESS_PAPER) {
				/* eq. (29): omega^2 times the link's own modal mass */
				double w = 2 * M_PI * lk->clamped_hz[a];
				m->kmat[o + a][o + a] = w * w * lk->rho_kg_m * lk->mphi[a][a];
			} else {
				for (int b = 0; b < nm; b++)
					m->kmat[o + a][o + b] = lk->kphi[a][b]; /* eq. (17) */
			}
		}
		if (mc->damping == CFG_DAMPING_PAPER)
			for (int a = 0; a < nm; a++)
				m->dmat[o + a][o + a] = 0.1 * sqrt(m->kmat[o + a][o + a]); /* eq. (30) */
	}
	if (mc->foreshortening == CFG_TRUE) {
		/* link 1 carries its own mass (hub 2's rides on u1(l1), in the
		 * dynamics); link 2 its own and the payload's */
		m->foreshortening = true;
		ret = model_link_foreshortening(&m->link[0], 0, &m->fs[0]);
		if (!ret)
			ret = model_link_foreshortening(&m->link[1], mp, &m->fs[1]);
		if (ret) {
			errmsg(err, errlen,
			       "model: out of memory for the foreshortening integrals");
			return ret;
		}
	}
	mass_basis(m);
	/* the block solve needs a constant M_bb, which foreshortening's
	 * int dm2 h2 h2' (u2's own rate squared) breaks */
	if (m->foreshortening)
		m->blk = false;
	m->period_s = period_s;
	if (mc->damping == CFG_DAMPING_MODAL) {
		ret = model_modal_damping(m, mc->damping_ratio, mc->pose_theta2_rad);
		if (ret) {
			errmsg(err, errlen, "%s",
			       ret == -ENOMEM
				   ? "model: out of memory for the coupled modes"
				   : "model: the coupled modes for damping could not be found");
			return ret;
		}
	}
	return model_set_substeps(m, mc->substeps, err, errlen);
}
