/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * plugin.c - control plugins (plugin.h): found, checked, loaded, set up
 * and called.  Everything but plugin_reset and plugin_step is init-time.
 */
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "daemon/plugin.h"
#include "hal/clock.h"

/* Owned by root, not writable by group or others: @what names it in @err. */
static int trusted_stat(const struct stat *st, const char *what, const char *name, char *err,
			size_t errlen)
{
	if (st->st_uid != 0) {
		errmsg(err, errlen, "%s %s is owned by uid %u, not root", what, name,
		       (unsigned)st->st_uid);
		return -EINVAL;
	}
	if (st->st_mode & (S_IWGRP | S_IWOTH)) {
		errmsg(err, errlen, "%s %s is writable by %s", what, name,
		       st->st_mode & S_IWOTH ? "others" : "its group");
		return -EINVAL;
	}
	return 0;
}

/* The directory @dir (resolved) and each one above it up to /, trusted. */
static int trusted_dirs_up(const char *dir, char *err, size_t errlen)
{
	char d[PATH_MAX];
	struct stat st;

	snprintf(d, sizeof(d), "%s", dir);
	for (;;) {
		char *slash;
		int ret;

		if (stat(d[0] ? d : "/", &st)) {
			errmsg(err, errlen, "directory %s: %s", d[0] ? d : "/", strerror(errno));
			return -EINVAL;
		}
		ret = trusted_stat(&st, "directory", d[0] ? d : "/", err, errlen);
		if (ret || !d[0] || !strcmp(d, "/"))
			return ret;
		slash = strrchr(d, '/');
		if (!slash)
			return 0;
		*slash = '\0';
	}
}

/* Is @path (resolved) inside directory @dir (resolved)? */
static bool inside(const char *path, const char *dir)
{
	size_t n = strlen(dir);

	if (n && dir[n - 1] == '/')
		n--;
	return !strncmp(path, dir, n) && path[n] == '/';
}

/* A path with "." or ".." components (or "//"), which only a resolution can judge. */
static bool has_dots(const char *s)
{
	for (const char *c = s; *c; c++) {
		if (*c != '/')
			continue;
		if (c[1] == '/' || (c[1] == '.' && (c[2] == '/' || !c[2])) ||
		    (c[1] == '.' && c[2] == '.' && (c[3] == '/' || !c[3])))
			return true;
	}
	return false;
}

/*
 * @name (a path, or a bare name looked up in @dirs) resolved into @out;
 * with @trusted_only it must lie inside one of @dirs, each trusted.
 */
static int find_file(const char *name, const char *dirs, bool trusted_only, char *out,
		     size_t outlen, char *err, size_t errlen)
{
	char list[sizeof(((struct cfg *)0)->daemon.plugin_dirs)], cand[PATH_MAX], *save = NULL;
	char *real = NULL;
	bool bare = !strchr(name, '/'), found = false;
	int ret = 0;

	if (trusted_only && !bare && (name[0] != '/' || has_dots(name))) {
		errmsg(err, errlen,
		       "%s: a client's plugin is named by an absolute path without "
		       ". or .. (or by its bare name), inside daemon.plugin_dirs (%s)",
		       name, dirs);
		return -EINVAL;
	}
	snprintf(list, sizeof(list), "%s", dirs);
	for (char *d = strtok_r(list, ":", &save); d && !found; d = strtok_r(NULL, ":", &save)) {
		char *rd;

		if (bare) {
			snprintf(cand, sizeof(cand), "%s/%s", d, name);
			if (access(cand, F_OK))
				continue;
		} else if (!trusted_only || !inside(name, d)) {
			continue;
		} else {
			snprintf(cand, sizeof(cand), "%s", name);
		}
		found = true;
		if (!trusted_only)
			break;
		if (d[0] != '/') {
			errmsg(err, errlen, "daemon.plugin_dirs: %s is not an absolute path", d);
			return -EINVAL;
		}
		rd = realpath(d, NULL);
		if (!rd) {
			errmsg(err, errlen, "daemon.plugin_dirs: %s: %s", d, strerror(errno));
			return errno == ENOMEM ? -ENOMEM : -EINVAL;
		}
		ret = trusted_dirs_up(rd, err, errlen);
		if (!ret) {
			real = realpath(cand, NULL);
			if (!real) {
				errmsg(err, errlen, "%s: %s", cand, strerror(errno));
				ret = -EINVAL;
			} else if (!inside(real, rd)) {
				errmsg(err, errlen,
				       "%s resolves to %s, outside daemon.plugin_dirs (%s)", cand,
				       real, dirs);
				ret = -EINVAL;
			}
		}
		free(rd);
	}
	if (!found && bare) {
		errmsg(err, errlen, "%s: no such plugin in daemon.plugin_dirs (%s)", name, dirs);
		return -EINVAL;
	}
	if (!found) {
		if (trusted_only) {
			errmsg(err, errlen,
			       "%s: outside daemon.plugin_dirs (%s): a client's experiment may "
			       "load a plugin only from those",
			       name, dirs);
			return -EINVAL;
		}
		snprintf(cand, sizeof(cand), "%s", name);
	}
	if (!ret && !real) {
		real = realpath(cand, NULL);
		if (!real) {
			errmsg(err, errlen, "%s: %s", cand, strerror(errno));
			ret = errno == ENOMEM ? -ENOMEM : -EINVAL;
		}
	}
	if (!ret)
		snprintf(out, outlen, "%s", real);
	free(real);
	return ret;
}

int plugin_open(struct plugin *p, const struct cfg *c, const char *dirs, bool trusted_only,
		char *err, size_t errlen)
{
	const char *name = c->control.plugin.path;
	char why[CFG_ERR_MAX], proc[64], dir[CFG_PATH_MAX], *slash;
	struct stat st;
	int fd, ret;

	memset(p, 0, sizeof(*p));
	ret = find_file(name, dirs, trusted_only, p->path, sizeof(p->path), why, sizeof(why));
	if (ret)
		goto fail;
	fd = open(p->path, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
	if (fd < 0) {
		errmsg(why, sizeof(why), "%s: %s", p->path, strerror(errno));
		ret = -EINVAL;
		goto fail;
	}
	if (fstat(fd, &st) || !S_ISREG(st.st_mode)) {
		errmsg(why, sizeof(why), "%s: not a regular file", p->path);
		ret = -EINVAL;
		goto fail_fd;
	}
	if (trusted_only) {
		snprintf(dir, sizeof(dir), "%s", p->path);
		slash = strrchr(dir, '/');
		if (slash)
			*slash = '\0';
		ret = trusted_stat(&st, "file", p->path, why, sizeof(why));
		if (!ret)
			ret = trusted_dirs_up(dir, why, sizeof(why));
		if (ret)
			goto fail_fd;
	}
	/* the descriptor just checked is the file loaded: no second lookup by name */
	snprintf(proc, sizeof(proc), "/proc/self/fd/%d", fd);
	p->dl = dlopen(proc, RTLD_NOW | RTLD_LOCAL);
	if (!p->dl) {
		const char *e = dlerror();

		errmsg(why, sizeof(why), "cannot load it: %s", e ? e : "?");
		ret = -EINVAL;
		goto fail_fd;
	}
	close(fd);
	p->d = dlsym(p->dl, FLEXRIG_CONTROLLER_SYMBOL);
	if (!p->d) {
		errmsg(why, sizeof(why), "no symbol %s (a plugin exports its descriptor under it)",
		       FLEXRIG_CONTROLLER_SYMBOL);
		ret = -EINVAL;
		goto fail;
	}
	if (p->d->abi_version != FLEXRIG_CONTROLLER_ABI) {
		errmsg(why, sizeof(why),
		       "built for controller ABI %u; this flexrig speaks ABI %d: "
		       "rebuild it against this flexrig's controller.h",
		       (unsigned)p->d->abi_version, FLEXRIG_CONTROLLER_ABI);
		ret = -EINVAL;
		goto fail;
	}
	if (!p->d->init || !p->d->step) {
		errmsg(why, sizeof(why), "its descriptor has no %s function",
		       p->d->init ? "step" : "init");
		ret = -EINVAL;
		goto fail;
	}
	return 0;

fail_fd:
	close(fd);
fail:
	errmsg(err, errlen, "control.plugin.path: plugin %s: %s", name, why);
	plugin_close(p);
	return ret;
}

/* The resolved config as YAML text, for the plugin's init. */
static char *config_text(const struct cfg *c)
{
	char *buf = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&buf, &len);

	if (!f)
		return NULL;
	cfg_print(c, f);
	if (fclose(f)) {
		free(buf);
		return NULL;
	}
	return buf;
}

/* The setup's LQR part, from design @g, copied row-major without padding. */
static void setup_lqr(struct plugin *p, const struct lqg_ctl *g, double band_rad)
{
	struct flexrig_ctl_setup *s = &p->setup;
	int nx = g->n, nq = g->n / 2;

	for (int i = 0; i < LQG_NU; i++) {
		for (int j = 0; j < nx; j++)
			p->kx[i * nx + j] = g->kx[i][j];
		for (int j = 0; j < LQG_NU; j++) {
			p->ku[i * LQG_NU + j] = g->ku[i][j];
			p->fu[i * LQG_NU + j] = g->fu[i][j];
		}
		p->fv[i] = g->fv[i];
	}
	for (int q = 0; q < nq; q++)
		for (int i = 0; i < LQG_NU; i++)
			p->fq[q * LQG_NU + i] = g->fq[q][i];
	for (int j = 0; j < 2; j++)
		for (int q = 0; q < nq; q++)
			p->tip_q[j * nq + q] = g->tip_q[j][q];
	for (int j = 0; j < g->ni; j++) {
		for (int i = 0; i < LQG_NU; i++)
			p->ki[i * g->ni + j] = g->ki[i][j];
		for (int q = 0; q < nx; q++)
			p->ang[j * nx + q] = g->ang[j][q];
	}
	s->have_lqr = 1;
	s->lqr_tip = g->tip;
	s->lqr_kx = p->kx;
	s->lqr_ku = p->ku;
	s->lqr_fq = p->fq;
	s->lqr_fu = p->fu;
	s->lqr_fv = p->fv;
	s->lqr_tip_q = p->tip_q;
	s->lqr_ni = g->ni;
	s->lqr_ki = p->ki;
	s->lqr_ang = p->ang;
	s->lqr_integral_band_rad = band_rad;
}

int plugin_init(struct plugin *p, const struct cfg *c, const struct model *obs,
		const double *kalman_m, const struct lqg_ctl *g, bool dry_run, char *err,
		size_t errlen)
{
	struct flexrig_ctl_setup *s = &p->setup;
	const char *name = p->d->name ? p->d->name : "?";
	char why[CFG_ERR_MAX];
	int ret;

	p->config_yaml = config_text(c);
	if (!p->config_yaml) {
		errmsg(err, errlen, "plugin %s: out of memory for its setup", name);
		return -ENOMEM;
	}
	ret = lqg_plant_make(&p->plant, obs, c, why, sizeof(why));
	if (ret) {
		errmsg(err, errlen, "plugin %s: %s", name, why);
		return ret == -ENOMEM ? ret : -EINVAL;
	}
	s->abi_version = FLEXRIG_CONTROLLER_ABI;
	s->size = sizeof(*s);
	s->path = p->path;
	s->experiment = c->name;
	s->config_yaml = p->config_yaml;
	s->dry_run = dry_run;
	s->period_s = c->loop.period_ms * 1e-3;
	s->duration_s = c->loop.duration_s;
	for (int j = 0; j < 2; j++) {
		double lim = fmin(c->control.joints[j].limit_V, c->safety.dac_limit_V[j]);

		p->lo_V[j] = s->out_lo_V[j] = fmax(-lim, c->backend.dac[j].min_V);
		p->hi_V[j] = s->out_hi_V[j] = fmin(lim, c->backend.dac[j].max_V);
		s->theta_limit_rad[j] = c->safety.theta_limit_rad[j];
		s->link_length_m[j] = c->rig.links[j].length_m;
		s->gauge_position_m[j] = c->rig.links[j].gauge_position_m;
	}
	s->feedback_tip = c->control.feedback == CFG_FEEDBACK_TIP;
	s->nx = p->plant.n;
	s->nu = LQG_NU;
	s->ny = LQG_NY;
	s->phi = p->plant.phi;
	s->gam = p->plant.gam;
	s->c = p->plant.c;
	for (int j = 0; j < 2; j++) /* rows MODEL_X_MAX apart in the plant: nx apart here */
		for (int i = 0; i < p->plant.n; i++)
			p->tip[j * p->plant.n + i] = p->plant.tip[j][i];
	s->tip = p->tip;
	s->have_estimator = kalman_m != NULL;
	s->kalman_m = kalman_m;
	if (g)
		setup_lqr(p, g, c->control.lqr.integral_band_rad);
	for (int i = 0; i < c->control.plugin.params.n; i++) {
		p->params[i].key = c->control.plugin.params.p[i].key;
		p->params[i].value = c->control.plugin.params.p[i].value;
		p->params[i].taken = 0;
	}
	s->params = p->params;
	s->n_params = c->control.plugin.params.n;
	p->max_step_ns = (int64_t)(c->control.plugin.max_step_share * c->loop.period_ms * 1e6);
	p->max_bad = c->control.plugin.max_bad_outputs;

	why[0] = '\0';
	ret = p->d->init(s, &p->state, why, sizeof(why));
	if (ret) {
		errmsg(err, errlen, "control.plugin: plugin %s (%s): its init failed: %s", name,
		       p->path, why[0] ? why : "(it gave no reason)");
		return -EINVAL;
	}
	p->inited = true;
	for (int i = 0; i < s->n_params; i++) {
		if (!p->params[i].taken) {
			errmsg(
			    err, errlen,
			    "control.plugin.params.%s: plugin %s takes no parameter of that name",
			    p->params[i].key, name);
			return -EINVAL;
		}
	}
	return 0;
}

void plugin_reset(struct plugin *p)
{
	if (p->d->reset)
		p->d->reset(p->state);
	p->bad_in_a_row = 0;
	p->bad_total = 0;
	p->step_ns = p->step_max_ns = 0;
}

enum plugin_result plugin_step(struct plugin *p, double out_V[2], char *msg, size_t len)
{
	double v[2] = {NAN, NAN};
	int64_t t0, dt;
	bool bad = false;

	t0 = mono_ns();
	p->d->step(p->state, &p->in, v);
	dt = mono_ns() - t0;
	p->step_ns = dt;
	if (dt > p->step_max_ns)
		p->step_max_ns = dt;
	for (int j = 0; j < 2; j++) {
		double u = v[j];

		if (!isfinite(u) || u < p->lo_V[j] || u > p->hi_V[j]) {
			bad = true;
			u = !isfinite(u) ? 0 : u < p->lo_V[j] ? p->lo_V[j] : p->hi_V[j];
		}
		out_V[j] = u;
	}
	if (dt > p->max_step_ns) {
		out_V[0] = out_V[1] = 0;
		snprintf(msg, len,
			 "%s: a step took %.3g ms, beyond control.plugin.max_step_share "
			 "(%.3g ms of the period)",
			 p->d->name ? p->d->name : "?", (double)dt * 1e-6,
			 (double)p->max_step_ns * 1e-6);
		return PLUGIN_SLOW;
	}
	if (!bad) {
		p->bad_in_a_row = 0;
		return PLUGIN_OK;
	}
	p->bad_total++;
	if (++p->bad_in_a_row < p->max_bad)
		return PLUGIN_OK;
	out_V[0] = out_V[1] = 0;
	snprintf(msg, len,
		 "%s: %d outputs in a row not finite or outside the limits "
		 "(last: %.4g V, %.4g V; limits [%.4g, %.4g] V, [%.4g, %.4g] V)",
		 p->d->name ? p->d->name : "?", p->bad_in_a_row, v[0], v[1], p->lo_V[0], p->hi_V[0],
		 p->lo_V[1], p->hi_V[1]);
	return PLUGIN_BAD_OUTPUT;
}

void plugin_print(const struct plugin *p, FILE *f)
{
	fprintf(f, "# plugin: %s, version %s, controller ABI %u, from %s\n",
		p->d->name ? p->d->name : "?", p->d->version ? p->d->version : "?",
		(unsigned)p->d->abi_version, p->path);
	fprintf(f, "# plugin parameters taken: %s", p->setup.n_params ? "" : "none");
	for (int i = 0; i < p->setup.n_params; i++)
		fprintf(f, "%s%s = %s", i ? ", " : "", p->params[i].key, p->params[i].value);
	fprintf(f, "\n# plugin inputs: %s%s\n",
		p->setup.have_estimator ? "the Kalman estimate"
					: "no estimate (estimator.type none)",
		p->setup.have_lqr ? ", the LQR design" : "");
}

void plugin_close(struct plugin *p)
{
	if (p->inited && p->d->fini)
		p->d->fini(p->state);
	p->inited = false;
	if (p->dl)
		dlclose(p->dl);
	p->dl = NULL;
	p->d = NULL;
	free(p->config_yaml);
	p->config_yaml = NULL;
}
