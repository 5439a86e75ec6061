/* Network management of the slave: the power-on and reset values of the dictionary, the
 * NMT commands, boot-up and heartbeat, the heartbeat consumer and emergency messages. */
#include "canopen.h"

/* NMT command specifiers (CiA 301, 7.2.8.3.1). */
#define NMT_START 0x01u
#define NMT_STOP 0x02u
#define NMT_ENTER_PRE_OPERATIONAL 0x80u
#define NMT_RESET_NODE 0x81u
#define NMT_RESET_COMMUNICATION 0x82u

/* EMCY data: error code, error register, then the manufacturer bytes. */
#define EMCY_REGISTER_AT 2
#define EMCY_STATE_AT 3
#define EMCY_NMT_AT 4

/* Reactions of object 0x6007 (abort connection option code) to a lost master. */
#define ABORT_OPTION_FAULT 1
#define ABORT_OPTION_DISABLE_VOLTAGE 2
#define ABORT_OPTION_QUICK_STOP 3

/* The predefined mappings of RPDO1, TPDO1 and TPDO2. */
static const uint32_t rpdo1_map[] = {CO_MAP_ENTRY(0x6040u, 0u, 16u),  /* controlword */
                                     CO_MAP_ENTRY(0x6071u, 0u, 16u)}; /* target torque */
static const uint32_t tpdo1_map[] = {CO_MAP_ENTRY(0x6041u, 0u, 16u),  /* statusword */
                                     CO_MAP_ENTRY(0x6061u, 0u, 8u),   /* mode display */
                                     CO_MAP_ENTRY(0x6077u, 0u, 16u)}; /* torque actual */
static const uint32_t tpdo2_map[] = {CO_MAP_ENTRY(0x6064u, 0u, 32u),  /* position actual */
                                     CO_MAP_ENTRY(0x606Cu, 0u, 32u)}; /* velocity actual */

static void map_default(sp_co_pdo_t *p, const uint32_t *map, size_t n_map)
{
    size_t i;

    p->cob_id &= ~CO_COB_INVALID;
    p->n_map = (uint8_t)n_map;
    for (i = 0; i < n_map; ++i) {
        p->map[i] = map[i];
    }
}

/* The predefined connection set (CiA 301, 7.3.5): RPDO1 carries the controlword and the
 * target torque, TPDO1 the statusword, the mode shown and the torque actual value, TPDO2
 * position and velocity actual values; all four synchronous on every SYNC. The other
 * PDOs exist with their predefined identifiers, marked not valid and unmapped. */
static void pdo_defaults(sp_cia402_t *d)
{
    int k;
    int j;

    for (k = 0; k < SP_CO_PDO_COUNT; ++k) {
        sp_co_pdo_t *p[2];
        p[0] = &d->rpdo[k];
        p[1] = &d->tpdo[k];
        for (j = 0; j < 2; ++j) {
            int m;
            p[j]->cob_id = (uint32_t)(j == 0 ? CO_FC_RPDO1 : CO_FC_TPDO1) +
                           CO_FC_PDO_STEP * (uint32_t)k +
                           d->node_id + CO_COB_INVALID + CO_COB_NO_RTR;
            p[j]->type = 1u;
            p[j]->inhibit_100us = 0u;
            p[j]->event_ms = 0u;
            p[j]->n_map = 0u;
            for (m = 0; m < SP_CO_MAP_MAX; ++m) {
                p[j]->map[m] = 0u;
            }
            p[j]->syncs = 0u;
            p[j]->age = 0u;
            p[j]->seen = 0u;
            p[j]->latched = 0u;
            p[j]->sent = 0u;
        }
    }
    map_default(&d->rpdo[0], rpdo1_map, sizeof rpdo1_map / sizeof rpdo1_map[0]);
    map_default(&d->tpdo[0], tpdo1_map, sizeof tpdo1_map / sizeof tpdo1_map[0]);
    map_default(&d->tpdo[1], tpdo2_map, sizeof tpdo2_map / sizeof tpdo2_map[0]);
    for (k = 0; k < SP_CO_PDO_COUNT; ++k) {
        co_pdo_recompute(&d->rpdo[k]);
        co_pdo_recompute(&d->tpdo[k]);
    }
}

static void boot_up(sp_cia402_t *d)
{
    uint8_t zero = 0u;

    d->nmt = (uint8_t)sp_co_nmt_pre_operational;
    co_enqueue(d, CO_FC_HEARTBEAT + d->node_id, &zero, 1u);
}

/* Communication reset: the objects 0x1000..0x1FFF back to their power-on values, any
 * SDO transfer dropped, the monitors disarmed, then boot-up into PRE-OPERATIONAL. */
void co_reset_comm(sp_cia402_t *d)
{
    d->error_register = 0u;
    d->sync_cob = CO_COB_SYNC;
    d->cycle_us = 0u;
    d->sync_limit = 0u;
    d->sync_age = 0u;
    d->sync_seen = 0u;
    d->sync_due = 0u;
    d->heartbeat_ms = d->cfg.heartbeat_ms;
    d->hb_period = co_steps(d, CO_S_PER_MS * (double)d->heartbeat_ms);
    d->hb_consumer = 0u;
    d->hb_limit = 0u;
    d->hb_age = 0u;
    d->hb_seen = 0u;
    d->sdo.active = 0u;
    pdo_defaults(d);
    boot_up(d);
}

/* Application reset: the drive profile's objects too (the plant keeps turning: a
 * drive's reset does not stop its shaft). */
void co_reset_app(sp_cia402_t *d)
{
    static const uint8_t label[] = "sixpole";
    size_t i;

    for (i = 0; i + 1u < sizeof label; ++i) {
        d->label[i] = label[i];
    }
    d->label_len = (uint8_t)(sizeof label - 1u);
    d->last_abort = 0u;
    co_drive_reset(d);
    co_reset_comm(d);
}

void co_enqueue(sp_cia402_t *d, uint32_t id, const uint8_t *data, uint8_t len)
{
    uint8_t i;

    if (d->tx_len >= SP_CO_TX_QUEUE) {
        co_add(&d->counts.tx_dropped, 1u);
        return;
    }
    d->tx_id[d->tx_len] = (uint16_t)id;
    d->tx_dlc[d->tx_len] = len;
    for (i = 0; i < SP_CO_FRAME_LEN; ++i) {
        d->tx_data[d->tx_len][i] = i < len ? data[i] : 0u;
    }
    d->tx_len = (uint8_t)(d->tx_len + 1u);
}

size_t co_flush(sp_cia402_t *d, sp_can_frame_t *out, size_t at, size_t out_len)
{
    uint8_t q;

    for (q = 0; q < d->tx_len; ++q) {
        size_t i;
        if (at >= out_len) {
            co_add(&d->counts.tx_dropped, 1u);
            continue;
        }
        out[at].id = d->tx_id[q];
        out[at].flags = 0u;
        out[at].len = d->tx_dlc[q];
        for (i = 0; i < SP_CAN_MAX_LEN; ++i) {
            out[at].data[i] = i < SP_CO_FRAME_LEN ? d->tx_data[q][i] : 0u;
        }
        ++at;
    }
    d->tx_len = 0u;
    return at;
}

/* EMCY: error code, error register, five manufacturer bytes (the 402 state, the NMT
 * state, zero). Sent in every NMT state but STOPPED. */
void co_emcy(sp_cia402_t *d, uint16_t code)
{
    uint8_t data[SP_CO_FRAME_LEN];
    int i;

    data[0] = (uint8_t)(code & EMU_BYTE_MASK);
    data[1] = (uint8_t)(code >> EMU_BYTE_BITS);
    data[EMCY_REGISTER_AT] = d->error_register;
    data[EMCY_STATE_AT] = d->state;
    data[EMCY_NMT_AT] = d->nmt;
    for (i = EMCY_NMT_AT + 1; i < SP_CO_FRAME_LEN; ++i) {
        data[i] = 0u;
    }
    if (d->nmt == (uint8_t)sp_co_nmt_stopped) {
        return;
    }
    co_add(&d->counts.emcy, 1u);
    co_enqueue(d, CO_FC_EMCY + d->node_id, data, SP_CO_FRAME_LEN);
}

sp_co_rx_t co_nmt_receive(sp_cia402_t *d, const sp_can_frame_t *f)
{
    if (f->len != 2u) {
        return sp_co_rx_wrong_length;
    }
    if (f->data[1] != 0u && f->data[1] != d->node_id) {
        return sp_co_rx_unknown_id;
    }
    switch (f->data[0]) {
    case NMT_START:
        if (d->nmt != (uint8_t)sp_co_nmt_operational) {
            int k;
            d->sync_seen = 0u;
            for (k = 0; k < SP_CO_PDO_COUNT; ++k) {
                d->rpdo[k].seen = 0u;
                d->tpdo[k].sent = 0u;
                d->tpdo[k].syncs = 0u;
            }
        }
        d->nmt = (uint8_t)sp_co_nmt_operational;
        break;
    case NMT_STOP:
        d->nmt = (uint8_t)sp_co_nmt_stopped;
        d->sdo.active = 0u;
        break;
    case NMT_ENTER_PRE_OPERATIONAL: d->nmt = (uint8_t)sp_co_nmt_pre_operational; break;
    case NMT_RESET_NODE: co_reset_app(d); break;
    case NMT_RESET_COMMUNICATION: co_reset_comm(d); break;
    default: return sp_co_rx_bad_command;
    }
    return sp_co_rx_nmt;
}

sp_co_rx_t co_heartbeat_receive(sp_cia402_t *d, const sp_can_frame_t *f)
{
    if (f->len != 1u) {
        return sp_co_rx_wrong_length;
    }
    d->hb_age = 0u;
    d->hb_seen = 1u;
    return sp_co_rx_heartbeat;
}

/* The master went silent: report it, then react as 0x6007 says (CiA 402, 6.2.1):
 * 1 fault, 2 disable voltage, 3 quick stop, 0 nothing beyond the EMCY. */
void co_comm_loss(sp_cia402_t *d, uint16_t code)
{
    d->error_register |= CO_ERR_GENERIC | CO_ERR_COMMUNICATION;
    switch (d->abort_option) {
    case ABORT_OPTION_FAULT:
        d->error_code = code;
        d->state = (uint8_t)sp_cia402_fault;
        break;
    case ABORT_OPTION_DISABLE_VOLTAGE:
        if (d->state != (uint8_t)sp_cia402_fault) {
            d->state = (uint8_t)sp_cia402_switch_on_disabled;
        }
        break;
    case ABORT_OPTION_QUICK_STOP:
        if (d->state == (uint8_t)sp_cia402_operation_enabled) {
            d->state = (uint8_t)sp_cia402_quick_stop_active;
        }
        break;
    default: break;
    }
    co_emcy(d, code);
}
