/* SPDX-License-Identifier: MIT
 * comms.c — message-level links (see comms.h). Messages to several receivers are
 * tracked once per receiver, so loss and arrival are decided per path. */
#include "comms.h"

#include <math.h>
#include <string.h>

com_def com_def_acoustic(void)
{
    com_def d;
    memset(&d, 0, sizeof d);
    d.kind = COM_ACOUSTIC;
    d.bitrate_bps = 1000;
    d.max_range_m = 3000;
    d.processing_s = 0.3;
    d.sound_speed_mps = 1500;
    d.loss_near = 0.02;
    d.loss_far = 0.5;
    d.half_duplex = 1;
    return d;
}

com_def com_def_radio(void)
{
    com_def d;
    memset(&d, 0, sizeof d);
    d.kind = COM_RADIO;
    d.bitrate_bps = 9600;
    d.max_range_m = 10000;
    d.processing_s = 0.05;
    d.loss_near = 0.01;
    d.loss_far = 0.2;
    d.surface_only = 1;
    return d;
}

double com_loss_probability(const com_def *d, double r)
{
    if (r > d->max_range_m)
        return 1;
    /* rises with the square of range: spreading and absorption make the last part of
     * the range the marginal one */
    double f = r / d->max_range_m;
    return d->loss_near + (d->loss_far - d->loss_near) * f * f;
}

shl_code com_init(com_net *c, const com_def *d, int n, shl_err *e)
{
    memset(c, 0, sizeof *c);
    if (n < 1 || n > COM_MAX_NODES)
        return shl_fail(e, SHL_EINVAL, "nodes", "1..%d nodes on a link", COM_MAX_NODES);
    if (!(d->bitrate_bps > 0) || !isfinite(d->bitrate_bps))
        return shl_fail(e, SHL_EINVAL, "bitrate_bps", "bit rate must be > 0");
    if (!(d->max_range_m > 0) || !(d->processing_s >= 0))
        return shl_fail(e, SHL_EINVAL, "max_range_m", "range must be > 0 and processing ≥ 0");
    if (d->kind == COM_ACOUSTIC && !(d->sound_speed_mps > 1000 && d->sound_speed_mps < 2000))
        return shl_fail(e, SHL_EINVAL, "sound_speed_mps", "sound speed must be 1000..2000 m/s");
    if (!(d->loss_near >= 0 && d->loss_near <= 1 && d->loss_far >= d->loss_near && d->loss_far <= 1))
        return shl_fail(e, SHL_EINVAL, "loss", "need 0 ≤ loss_near ≤ loss_far ≤ 1");
    if (d->slot_s < 0 || (d->slot_s > 0 && d->n_slots < 1))
        return shl_fail(e, SHL_EINVAL, "slot_s", "a slot schedule needs slot_s > 0 and n_slots ≥ 1");
    c->def = *d;
    c->n = n;
    for (int i = 0; i < n; i++)
        c->tx_start[i] = c->busy_until[i] = -INFINITY; /* never talked */
    rng_seed(&c->rng, d->seed, 0xc0aa5 + (uint64_t)d->kind);
    return SHL_OK;
}

shl_code com_send(com_net *c, int src, int dst, int type, const void *payload, int bytes, double t,
                  shl_err *e)
{
    if (src < 0 || src >= c->n || dst < COM_BROADCAST || dst >= c->n || dst == src)
        return shl_fail(e, SHL_EINVAL, "node", "bad source or destination");
    if (bytes < 1 || bytes > COM_MAX_PAYLOAD)
        return shl_fail(e, SHL_EINVAL, "bytes", "1..%d bytes per message", COM_MAX_PAYLOAD);
    c->stats.queued++;
    if (c->q_len[src] == COM_QUEUE) {
        c->stats.dropped_queue++;
        return shl_fail(e, SHL_ERANGE, "queue", "node %d's transmit queue is full", src);
    }
    com_msg *m = &c->queue[src][c->q_len[src]++];
    memset(m, 0, sizeof *m);
    m->src = src;
    m->dst = dst;
    m->type = type;
    m->bytes = bytes;
    m->t_queued = t;
    if (payload)
        memcpy(m->payload, payload, (size_t)bytes);
    return SHL_OK;
}

/* May node i start a transmission at time t (its slot, its modem free)? */
static int may_talk(const com_net *c, int i, double t)
{
    if (t < c->busy_until[i])
        return 0;
    if (c->def.slot_s <= 0)
        return 1;
    double cycle = c->def.slot_s * c->def.n_slots;
    double in = fmod(t, cycle);
    int slot = (int)(in / c->def.slot_s);
    return slot == i % c->def.n_slots;
}

static double dist(const double *a, const double *b)
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

void com_step(com_net *c, double t, const double (*pos)[3], const int *at_surface)
{
    const com_def *d = &c->def;
    /* start transmissions */
    for (int i = 0; i < c->n; i++) {
        if (c->q_len[i] == 0 || !may_talk(c, i, t))
            continue;
        if (c->blackout[i] || c->absent[i] || (d->surface_only && !(at_surface && at_surface[i]))) {
            /* a silent node keeps its queue until it can talk again */
            continue;
        }
        com_msg m = c->queue[i][0];
        memmove(&c->queue[i][0], &c->queue[i][1], sizeof(com_msg) * (size_t)(c->q_len[i] - 1));
        c->q_len[i]--;
        double airtime = 8.0 * m.bytes / d->bitrate_bps;
        m.t_tx = t;
        c->tx_start[i] = t;
        c->busy_until[i] = t + airtime;
        c->stats.sent++;
        for (int j = 0; j < c->n; j++) {
            if (j == i || (m.dst != COM_BROADCAST && m.dst != j))
                continue;
            if (c->absent[j] && m.dst == COM_BROADCAST) {
                c->stats.unaddressed++;
                continue;
            }
            double r = dist(pos[i], pos[j]);
            double prop = d->kind == COM_ACOUSTIC ? r / d->sound_speed_mps : 0;
            com_msg w = m;
            w.dst = j;
            w.t_arrive = t + airtime + prop + d->processing_s;
            if (r > d->max_range_m) {
                c->stats.lost_range++;
                continue;
            }
            if (c->blackout[j] || c->absent[j] || (d->surface_only && !(at_surface && at_surface[j]))) {
                c->stats.lost_blackout++;
                continue;
            }
            if (rng_uniform(&c->rng) < com_loss_probability(d, r)) {
                c->stats.lost_noise++;
                continue;
            }
            if (c->n_flight == COM_IN_FLIGHT) {
                c->stats.dropped_queue++;
                continue;
            }
            c->flight[c->n_flight++] = w;
        }
    }
    /* arrivals: a half-duplex receiver that was talking during any part of the
     * reception loses the message */
    for (int k = 0; k < c->n_flight;) {
        com_msg *w = &c->flight[k];
        if (w->t_arrive > t) {
            k++;
            continue;
        }
        int j = w->dst;
        double end_rx = w->t_arrive - d->processing_s;
        double start_rx = end_rx - 8.0 * w->bytes / d->bitrate_bps;
        int collided = d->half_duplex && c->tx_start[j] < end_rx && c->busy_until[j] > start_rx;
        if (collided) {
            c->stats.lost_duplex++;
        } else if (c->in_len[j] < COM_INBOX) {
            c->inbox[j][c->in_len[j]++] = *w;
            c->stats.delivered++;
        } else {
            c->stats.dropped_queue++;
        }
        c->flight[k] = c->flight[--c->n_flight];
    }
}

int com_receive(com_net *c, int i, com_msg *out)
{
    if (i < 0 || i >= c->n || c->in_len[i] == 0)
        return 0;
    /* the oldest arrival first */
    int best = 0;
    for (int k = 1; k < c->in_len[i]; k++)
        if (c->inbox[i][k].t_arrive < c->inbox[i][best].t_arrive)
            best = k;
    *out = c->inbox[i][best];
    c->inbox[i][best] = c->inbox[i][--c->in_len[i]];
    return 1;
}

void com_set_blackout(com_net *c, int i, int on)
{
    if (i >= 0 && i < c->n)
        c->blackout[i] = on != 0;
}

void com_set_absent(com_net *c, int i, int on)
{
    if (i >= 0 && i < c->n)
        c->absent[i] = on != 0;
}
