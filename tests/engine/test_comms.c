/* SPDX-License-Identifier: MIT
 * test_comms.c — message-level links: propagation delay, loss against range, the slot
 * schedule, half duplex, blackouts, surface-only radio, determinism. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/comms.h"
#include "../test_util.h"

static com_net *net_of(com_def d, int n)
{
    com_net *c = malloc(sizeof *c);
    shl_err e;
    ck_assert_msg(com_init(c, &d, n, &e) == SHL_OK, "%s", e.msg);
    return c;
}

START_TEST(never_before_range_over_sound_speed)
{
    com_def d = com_def_acoustic();
    d.loss_near = d.loss_far = 0;
    com_net *c = net_of(d, 2);
    double pos[2][3] = {{0, 0, 10}, {1500, 0, 10}};
    ck_assert_int_eq(com_send(c, 0, 1, 7, "hello, leader", 13, 0.0, NULL), SHL_OK);
    double t, got = -1;
    com_msg m;
    for (t = 0; t < 5 && got < 0; t += 0.01) {
        com_step(c, t, (const double(*)[3])pos, NULL);
        if (com_receive(c, 1, &m))
            got = t;
    }
    double expect = 8.0 * 13 / 1000 + 1500.0 / 1500 + 0.3;
    ck_assert_msg(got >= expect - 1e-9 && got < expect + 0.011, "arrived at %.3f, expected %.3f", got, expect);
    ck_assert_int_eq(m.type, 7);
    ck_assert(memcmp(m.payload, "hello, leader", 13) == 0);
    ck_assert_double_eq_tol(m.t_arrive, expect, 1e-9);
    free(c);
}
END_TEST

START_TEST(loss_rises_with_range)
{
    com_def d = com_def_acoustic();
    d.half_duplex = 0;
    const double frac[3] = {0.1, 0.9, 1.1};
    for (int f = 0; f < 3; f++) {
        com_net *c = net_of(d, 2);
        double pos[2][3] = {{0, 0, 10}, {frac[f] * d.max_range_m, 0, 10}};
        int sent = 4000, got = 0;
        double t = 0;
        com_msg m;
        for (int k = 0; k < sent; k++) {
            com_send(c, 0, 1, 1, "x", 1, t, NULL);
            com_step(c, t, (const double(*)[3])pos, NULL);
            t += 0.02; /* airtime 8 ms: the modem is free again */
            while (com_receive(c, 1, &m))
                got++;
        }
        for (int k = 0; k < 500; k++, t += 0.02) {
            com_step(c, t, (const double(*)[3])pos, NULL);
            while (com_receive(c, 1, &m))
                got++;
        }
        double p = com_loss_probability(&d, frac[f] * d.max_range_m);
        double lost = 1.0 - (double)got / sent;
        double sigma = sqrt(p * (1 - p) / sent);
        ck_assert_msg(fabs(lost - p) <= 4 * sigma + 1e-12, "range %.0f %%: lost %.4f, expected %.4f", 100 * frac[f], lost, p);
        if (f == 2)
            ck_assert_int_eq(c->stats.lost_range, sent);
        free(c);
    }
}
END_TEST

START_TEST(slot_schedule_respected)
{
    com_def d = com_def_acoustic();
    d.loss_near = d.loss_far = 0;
    d.slot_s = 2.0;
    d.n_slots = 3;
    com_net *c = net_of(d, 3);
    double pos[3][3] = {{0, 0, 10}, {200, 0, 10}, {0, 200, 10}};
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 4; k++)
            com_send(c, i, COM_BROADCAST, i, "status", 6, 0.0, NULL);
    int delivered = 0;
    com_msg m;
    for (double t = 0; t < 60; t += 0.01) {
        com_step(c, t, (const double(*)[3])pos, NULL);
        for (int j = 0; j < 3; j++)
            while (com_receive(c, j, &m)) {
                delivered++;
                /* transmitted in the sender's own slot */
                int slot = (int)(fmod(m.t_tx, 6.0) / 2.0);
                ck_assert_int_eq(slot, m.src % 3);
            }
    }
    ck_assert_int_eq(delivered, 3 * 4 * 2); /* every message to both others */
    ck_assert_int_eq((int)c->stats.lost_duplex, 0);
    free(c);
}
END_TEST

START_TEST(half_duplex_loses_while_talking)
{
    com_def d = com_def_acoustic();
    d.loss_near = d.loss_far = 0;
    com_net *c = net_of(d, 2);
    double pos[2][3] = {{0, 0, 10}, {300, 0, 10}};
    /* both talk at once with long messages: each is deaf while it transmits */
    com_send(c, 0, 1, 1, "0123456789012345678901234567890123456789", 40, 0.0, NULL);
    com_send(c, 1, 0, 1, "0123456789012345678901234567890123456789", 40, 0.0, NULL);
    com_msg m;
    int got = 0;
    for (double t = 0; t < 5; t += 0.01) {
        com_step(c, t, (const double(*)[3])pos, NULL);
        got += com_receive(c, 0, &m) + com_receive(c, 1, &m);
    }
    ck_assert_int_eq(got, 0);
    ck_assert_int_eq((int)c->stats.lost_duplex, 2);
    free(c);
}
END_TEST

/* A vehicle out of the water (on deck, recovered) is not among a broadcast's receivers:
 * the run counted 306 such paths lost in coastal's seed 1, which the plan never sends.
 * A message addressed to it is still lost. */
START_TEST(absent_node_not_broadcast_to)
{
    com_def d = com_def_acoustic();
    d.loss_near = d.loss_far = 0;
    com_net *c = net_of(d, 3);
    double pos[3][3] = {{0, 0, 10}, {300, 0, 10}, {600, 0, 10}};
    com_set_absent(c, 2, 1);
    com_send(c, 0, COM_BROADCAST, 1, "st", 2, 0.0, NULL);
    com_send(c, 2, COM_BROADCAST, 1, "st", 2, 0.0, NULL); /* absent: stays queued */
    com_msg m;
    int got[3] = {0, 0, 0};
    for (double t = 0; t < 3; t += 0.01) {
        com_step(c, t, (const double(*)[3])pos, NULL);
        for (int i = 0; i < 3; i++)
            got[i] += com_receive(c, i, &m);
    }
    ck_assert_int_eq(got[1], 1);
    ck_assert_int_eq(got[2], 0);
    ck_assert_int_eq((int)c->stats.unaddressed, 1);
    ck_assert_int_eq((int)c->stats.lost_blackout, 0);
    ck_assert_int_eq((int)c->stats.sent, 1);
    ck_assert_int_eq(c->q_len[2], 1);
    com_send(c, 0, 2, 1, "cmd", 3, 3.0, NULL);
    for (double t = 3; t < 6; t += 0.01)
        com_step(c, t, (const double(*)[3])pos, NULL);
    ck_assert_int_eq((int)c->stats.lost_blackout, 1);
    /* back in the water: its queue goes out */
    com_set_absent(c, 2, 0);
    for (double t = 6; t < 9; t += 0.01) {
        com_step(c, t, (const double(*)[3])pos, NULL);
        got[0] += com_receive(c, 0, &m);
    }
    ck_assert_int_eq(got[0], 1);
    free(c);
}
END_TEST

START_TEST(blackout_and_surface_radio)
{
    com_def d = com_def_acoustic();
    d.loss_near = d.loss_far = 0;
    com_net *c = net_of(d, 2);
    double pos[2][3] = {{0, 0, 10}, {300, 0, 10}};
    com_set_blackout(c, 1, 1);
    com_send(c, 0, 1, 1, "cmd", 3, 0.0, NULL);
    com_msg m;
    int got = 0;
    for (double t = 0; t < 3; t += 0.01) {
        com_step(c, t, (const double(*)[3])pos, NULL);
        got += com_receive(c, 1, &m);
    }
    ck_assert_int_eq(got, 0);
    ck_assert_int_eq((int)c->stats.lost_blackout, 1);
    com_set_blackout(c, 1, 0);
    com_send(c, 0, 1, 1, "cmd", 3, 3.0, NULL);
    for (double t = 3; t < 6; t += 0.01) {
        com_step(c, t, (const double(*)[3])pos, NULL);
        got += com_receive(c, 1, &m);
    }
    ck_assert_int_eq(got, 1);
    free(c);
    /* radio: only between nodes at the surface; a submerged sender keeps its queue */
    com_def r = com_def_radio();
    r.loss_near = r.loss_far = 0;
    c = net_of(r, 2);
    int surf[2] = {0, 1};
    com_send(c, 0, 1, 2, "fix", 3, 0.0, NULL);
    got = 0;
    for (double t = 0; t < 2; t += 0.01) {
        com_step(c, t, (const double(*)[3])pos, surf);
        got += com_receive(c, 1, &m);
    }
    ck_assert_int_eq(got, 0);
    ck_assert_int_eq(c->q_len[0], 1);
    surf[0] = 1;
    for (double t = 2; t < 4; t += 0.01) {
        com_step(c, t, (const double(*)[3])pos, surf);
        got += com_receive(c, 1, &m);
    }
    ck_assert_int_eq(got, 1);
    ck_assert(m.t_arrive - m.t_tx < 0.06); /* no acoustic propagation */
    free(c);
}
END_TEST

START_TEST(deterministic_per_seed_and_bad_input)
{
    long got[2];
    for (int run = 0; run < 2; run++) {
        com_def d = com_def_acoustic();
        d.seed = 77;
        com_net *c = net_of(d, 2);
        double pos[2][3] = {{0, 0, 10}, {2500, 0, 10}};
        for (int k = 0; k < 500; k++) {
            com_send(c, 0, 1, 1, "x", 1, k * 0.05, NULL);
            com_step(c, k * 0.05, (const double(*)[3])pos, NULL);
        }
        got[run] = c->stats.lost_noise;
        free(c);
    }
    ck_assert_int_eq(got[0], got[1]);
    com_def bad = com_def_acoustic();
    bad.bitrate_bps = 0;
    com_net *c = malloc(sizeof *c);
    shl_err e;
    ck_assert_int_eq(com_init(c, &bad, 2, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "bitrate_bps");
    com_def ok = com_def_acoustic();
    com_init(c, &ok, 2, NULL);
    ck_assert_int_eq(com_send(c, 0, 0, 1, "x", 1, 0, &e), SHL_EINVAL);
    ck_assert_int_eq(com_send(c, 0, 1, 1, "x", 0, 0, &e), SHL_EINVAL);
    for (int k = 0; k < COM_QUEUE; k++)
        ck_assert_int_eq(com_send(c, 0, 1, 1, "x", 1, 0, NULL), SHL_OK);
    ck_assert_int_eq(com_send(c, 0, 1, 1, "x", 1, 0, &e), SHL_ERANGE);
    free(c);
}
END_TEST

Suite *suite_comms(void)
{
    Suite *s = suite_create("comms");
    TCase *tc = tcase_create("links");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, never_before_range_over_sound_speed);
    tcase_add_test(tc, loss_rises_with_range);
    tcase_add_test(tc, slot_schedule_respected);
    tcase_add_test(tc, half_duplex_loses_while_talking);
    tcase_add_test(tc, blackout_and_surface_radio);
    tcase_add_test(tc, absent_node_not_broadcast_to);
    tcase_add_test(tc, deterministic_per_seed_and_bad_input);
    suite_add_tcase(s, tc);
    return s;
}
