/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * can.c - drives and sensors on a CAN bus, through a SocketCAN raw
 * socket.  Each tick: an optional SYNC frame (CANopen style), then every
 * configured sensor frame must arrive before the receive deadline; the
 * motor commands go out as command frames.  The byte layout is
 * backend.can's, encoded and decoded by the pure functions of canframe.c.
 * Missing frames, short frames, error frames (bus-off among them) and
 * failed sends put the outputs at 0 V and are reported as faults.
 */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <net/if.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>

#include "config/errmsg.h"
#include "hal/can.h"
#include "hal/canframe.h"
#include "hal/clock.h"
#include "hal/hal.h"
#include "hal/unwrap.h"

_Static_assert(CANFRAME_DATA_MAX == CAN_MAX_DLEN, "classic CAN frames carry 8 bytes");

struct cn {
	int fd;
	struct cfg_can cc;
	uint32_t need;                  /* sensor signals every tick must bring */
	int64_t timeout_ns;
	struct canframe_rx rx;
	struct hal_unwrap uw[HAL_JOINTS];
	int64_t enc_base[HAL_JOINTS];   /* the first raw reading: where the count starts */
	bool primed;
	struct canframe_tx cmd, zero;
};

static canid_t wire_id(uint32_t id)
{
	return id > CAN_SFF_MASK ? (id & CAN_EFF_MASK) | CAN_EFF_FLAG : id;
}

int can_socket_open(const char *ifname, const uint32_t *ids, int n_ids, bool errors, char *err,
		    size_t errlen)
{
	struct can_filter f[CANFRAME_SENSORS + CANFRAME_TX_MAX];
	struct sockaddr_can addr = {.can_family = AF_CAN};
	struct ifreq ifr;
	can_err_mask_t em;
	int fd, e;

	if (strlen(ifname) >= IFNAMSIZ) {
		errmsg(err, errlen, "can: interface name '%s' is longer than %d characters", ifname,
		       IFNAMSIZ - 1);
		return -EINVAL;
	}
	if (n_ids > (int)(sizeof(f) / sizeof(f[0]))) {
		errmsg(err, errlen, "can: too many IDs to filter (%d)", n_ids);
		return -EINVAL;
	}
	fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
	if (fd < 0) {
		e = errno;
		errmsg(err, errlen, "can: socket(PF_CAN, CAN_RAW): %s%s", strerror(e),
		       e == EAFNOSUPPORT || e == EPROTONOSUPPORT
			   ? " (load the can and can-raw kernel modules)"
			   : "");
		return -e;
	}
	memset(&ifr, 0, sizeof(ifr));
	snprintf(ifr.ifr_name, sizeof(ifr.ifr_name), "%s", ifname);
	if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
		e = errno;
		errmsg(err, errlen, "can: no interface '%s' (backend.can.interface): %s", ifname,
		       strerror(e));
		goto err_close;
	}
	addr.can_ifindex = ifr.ifr_ifindex;
	if (ioctl(fd, SIOCGIFFLAGS, &ifr) == 0 && !(ifr.ifr_flags & IFF_UP)) {
		e = ENETDOWN;
		errmsg(err, errlen, "can: interface '%s' is down (ip link set %s up)", ifname,
		       ifname);
		goto err_close;
	}
	for (int i = 0; i < n_ids; i++) {
		f[i].can_id = wire_id(ids[i]);
		f[i].can_mask = CAN_EFF_FLAG | CAN_RTR_FLAG |
				(ids[i] > CAN_SFF_MASK ? CAN_EFF_MASK : CAN_SFF_MASK);
	}
	/* n_ids == 0 means receive nothing: an empty filter list does just that */
	if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, n_ids ? f : NULL,
		       (socklen_t)(n_ids * sizeof(f[0]))) < 0) {
		e = errno;
		errmsg(err, errlen, "can: CAN_RAW_FILTER: %s", strerror(e));
		goto err_close;
	}
	/* every error class but lost arbitration, which is ordinary bus traffic */
	em = errors ? CAN_ERR_MASK & ~CAN_ERR_LOSTARB : 0;
	if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &em, sizeof(em)) < 0) {
		e = errno;
		errmsg(err, errlen, "can: CAN_RAW_ERR_FILTER: %s", strerror(e));
		goto err_close;
	}
	if (bind(fd, (struct sockaddr *)&addr, sizeof(addr)) < 0) {
		e = errno;
		errmsg(err, errlen, "can: bind to '%s': %s", ifname, strerror(e));
		goto err_close;
	}
	return fd;

err_close:
	close(fd);
	return -e;
}

int can_send(int fd, uint32_t id, const uint8_t *data, unsigned len)
{
	struct can_frame fr;

	memset(&fr, 0, sizeof(fr));
	fr.can_id = wire_id(id);
	fr.len = (uint8_t)(len > CAN_MAX_DLEN ? CAN_MAX_DLEN : len);
	if (fr.len)
		memcpy(fr.data, data, fr.len);
	if (write(fd, &fr, sizeof(fr)) != (ssize_t)sizeof(fr))
		return errno ? -errno : -EIO;
	return 0;
}

int can_recv(int fd, uint32_t *id, uint8_t data[8], unsigned *len, bool *is_error)
{
	struct can_frame fr;
	ssize_t n = recv(fd, &fr, sizeof(fr), MSG_DONTWAIT);

	if (n < 0)
		return errno == EAGAIN || errno == EWOULDBLOCK ? 0 : -errno;
	if (n != (ssize_t)sizeof(fr))
		return -EBADMSG; /* a CAN FD frame on a classic socket cannot happen; be safe */
	*is_error = fr.can_id & CAN_ERR_FLAG;
	*id = fr.can_id & (fr.can_id & CAN_EFF_FLAG ? CAN_EFF_MASK : CAN_SFF_MASK);
	*len = fr.len > CAN_MAX_DLEN ? CAN_MAX_DLEN : fr.len;
	memcpy(data, fr.data, CAN_MAX_DLEN);
	return 1;
}

static int tx_all(int fd, const struct canframe_tx *tx)
{
	int ret = 0;

	for (int i = 0; i < tx->n; i++) {
		int r = can_send(fd, tx->id[i], tx->data[i], tx->len[i]);

		if (r && !ret)
			ret = r; /* keep sending: the other frames may still go out */
	}
	return ret;
}

static void cn_safe(void *priv)
{
	struct cn *c = priv;

	tx_all(c->fd, &c->zero);
}

static int cn_open(const struct cfg *cfg, void **priv, char *err, size_t errlen)
{
	const struct cfg_can *cc = &cfg->backend.can;
	uint32_t ids[CANFRAME_SENSORS];
	const double zero_V[HAL_JOINTS] = {0, 0};
	struct cn *c;
	int n, ret;

	ret = canframe_check(cc, err, errlen);
	if (ret)
		return ret;
	c = calloc(1, sizeof(*c));
	if (!c) {
		errmsg(err, errlen, "can: out of memory");
		return -ENOMEM;
	}
	c->cc = *cc;
	c->need = (1u << CANFRAME_SENSORS) - 1;
	c->timeout_ns = (int64_t)llround(cc->rx_timeout_ms * 1e6);
	n = canframe_sensor_ids(cc, ids);
	c->fd = can_socket_open(cc->interface, ids, n, true, err, errlen);
	if (c->fd < 0) {
		ret = c->fd;
		goto err_free;
	}
	canframe_tx_commands(cc, zero_V, &c->zero);
	for (int j = 0; j < HAL_JOINTS; j++) {
		const struct cfg_encoder *e = &cfg->backend.encoders[j];
		double step = cc->max_speed_rad_per_s * cfg->loop.period_ms * 1e-3 *
			      e->counts_per_rev / (2 * M_PI) / fabs(cc->encoders[j].scale);

		hal_unwrap_init(&c->uw[j], 8 * canframe_width(cc->encoders[j].format),
				(int64_t)ceil(step) + 1);
	}
	ret = tx_all(c->fd, &c->zero);
	if (ret) {
		errmsg(err, errlen, "can: %s: sending zero-volt commands: %s", cc->interface,
		       strerror(-ret));
		goto err_close;
	}
	*priv = c;
	return 0;

err_close:
	close(c->fd);
err_free:
	free(c);
	return ret;
}

/* Take every frame waiting: sensor frames into c->rx if @keep.  Return: faults. */
static uint32_t drain(struct cn *c, bool keep)
{
	uint32_t faults = 0, id = 0;
	uint8_t data[CAN_MAX_DLEN];
	unsigned len = 0;
	bool is_err = false;
	int r;

	while ((r = can_recv(c->fd, &id, data, &len, &is_err)) == 1) {
		if (is_err) {
			faults |= HAL_FAULT_IO; /* bus-off, controller or protocol error */
			continue;
		}
		if (keep && canframe_rx_sensors(&c->cc, id, data, len, &c->rx) < 0)
			faults |= HAL_FAULT_IO; /* a frame too short for its signals */
	}
	if (r < 0)
		faults |= HAL_FAULT_IO;
	return faults;
}

static int cn_read(void *priv, int64_t now_ns, struct hal_in *in)
{
	struct cn *c = priv;
	bool sync = c->cc.sync_id >= 0;
	int64_t deadline;
	int ret = 0;

	in->t_ns = now_ns;
	in->faults = 0;
	c->rx.seen = c->rx.bad = 0;
	/* with SYNC, what is queued answers an earlier tick: drop it (errors still count) */
	in->faults |= drain(c, !sync);
	if (sync && can_send(c->fd, (uint32_t)c->cc.sync_id, NULL, 0))
		in->faults |= HAL_FAULT_IO;
	deadline = mono_ns() + c->timeout_ns;
	while (!in->faults && (c->rx.seen & c->need) != c->need) {
		int64_t left = deadline - mono_ns();
		struct pollfd p = {.fd = c->fd, .events = POLLIN};
		struct timespec ts;

		if (left <= 0) {
			in->faults |= HAL_FAULT_TIMEOUT;
			break;
		}
		ts.tv_sec = left / 1000000000;
		ts.tv_nsec = left % 1000000000;
		if (ppoll(&p, 1, &ts, NULL) < 0 && errno != EINTR) {
			in->faults |= HAL_FAULT_IO;
			break;
		}
		in->faults |= drain(c, true);
	}
	if (!in->faults) {
		for (int j = 0; j < HAL_JOINTS; j++) {
			const struct cfg_can_signal *es = &c->cc.encoders[j], *bs = &c->cc.bridges[j];
			int64_t raw = c->rx.raw[CANFRAME_ENC0 + j], b = c->rx.raw[CANFRAME_BRIDGE0 + j];
			int64_t lim = canframe_raw_of(bs, INFINITY), low = canframe_raw_of(bs, -INFINITY);

			if (!c->primed)
				c->enc_base[j] = raw;
			if (!hal_unwrap_step(&c->uw[j], (uint64_t)raw))
				in->faults |= HAL_FAULT_ENCODER;
			in->enc_counts[j] = (int64_t)llround(
			    canframe_value(es, c->enc_base[j] + c->uw[j].count));
			/* the sender's converter at either end of its scale */
			if (b == lim || b == low)
				in->faults |= HAL_FAULT_ADC_SAT;
			in->bridge_V[j] = canframe_value(bs, b);
		}
		c->primed = true;
	}
	if (in->faults) {
		cn_safe(c);
		ret = in->faults & HAL_FAULT_TIMEOUT ? -ETIMEDOUT : -EIO;
	}
	return ret;
}

static int cn_write(void *priv, const struct hal_out *out)
{
	struct cn *c = priv;
	int ret;

	canframe_tx_commands(&c->cc, out->dac_V, &c->cmd);
	ret = tx_all(c->fd, &c->cmd);
	if (ret)
		cn_safe(c);
	return ret;
}

static void cn_close(void *priv)
{
	struct cn *c = priv;

	cn_safe(c);
	close(c->fd);
	free(c);
}

const struct hal_ops hal_can_ops = {
	.name = "can",
	.open = cn_open,
	.read = cn_read,
	.write = cn_write,
	.safe = cn_safe,
	.close = cn_close,
};

int can_zero_outputs(const struct cfg *cfg, FILE *out, char *err, size_t errlen)
{
	const struct cfg_can *cc = &cfg->backend.can;
	const double zero_V[HAL_JOINTS] = {0, 0};
	struct canframe_tx tx;
	int fd, ret;

	ret = canframe_check(cc, err, errlen);
	if (ret)
		return ret;
	fd = can_socket_open(cc->interface, NULL, 0, false, err, errlen);
	if (fd < 0)
		return fd;
	canframe_tx_commands(cc, zero_V, &tx);
	ret = tx_all(fd, &tx);
	if (ret)
		errmsg(err, errlen, "can: %s: sending zero-volt commands: %s", cc->interface,
		       strerror(-ret));
	else
		for (int i = 0; i < tx.n; i++)
			fprintf(out, "%s: zero-volt command frame %d sent (%d bytes)\n",
				cc->interface, tx.id[i], tx.len[i]);
	close(fd);
	return ret;
}
