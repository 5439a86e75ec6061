/* The EDS (CiA 306 electronic data sheet) of a configured CiA 402 drive, written from the
 * dictionary table in lib/ so that the file and the drive cannot disagree: every entry
 * with its type, access, PDO mapping, limits and power-on value. */
#include "eds.h"

#include <inttypes.h>

static int section_kind(uint16_t index)
{
    if (index == 0x1000u || index == 0x1001u || index == 0x1018u) {
        return 0; /* mandatory */
    }
    if (index >= 0x2000u && index < 0x6000u) {
        return 2; /* manufacturer */
    }
    return 1; /* optional */
}

static const char *access_name(uint8_t access)
{
    switch ((sp_co_access_t)access) {
    case sp_co_access_const: return "const";
    case sp_co_access_ro: return "ro";
    case sp_co_access_rw: return "rw";
    }
    return "ro";
}

static int64_t type_min(uint8_t type)
{
    switch (type) {
    case SP_CO_INTEGER8: return -128;
    case SP_CO_INTEGER16: return -32768;
    case SP_CO_INTEGER32: return -2147483647LL - 1;
    default: return 0;
    }
}

static int64_t type_max(uint8_t type)
{
    switch (type) {
    case SP_CO_INTEGER8: return 127;
    case SP_CO_INTEGER16: return 32767;
    case SP_CO_INTEGER32: return 2147483647LL;
    case SP_CO_UNSIGNED8: return 255;
    case SP_CO_UNSIGNED16: return 65535;
    default: return 4294967295LL;
    }
}

static int is_integer(uint8_t type)
{
    return type != SP_CO_REAL32 && type != SP_CO_VISIBLE_STRING;
}

/* The power-on value as the EDS writes it: hex for unsigned, decimal for signed, the
 * text of a string, a decimal number for REAL32. */
static void put_default(FILE *out, const sp_co_object_t *o, const uint8_t *buf, size_t len)
{
    uint32_t v = 0u;
    size_t i;

    if (o->type == SP_CO_VISIBLE_STRING) {
        fputs("DefaultValue=", out);
        if (fwrite(buf, 1, len, out) != len) {
            return; /* the stream's error flag is checked when the file is closed */
        }
        fputc('\n', out);
        return;
    }
    for (i = 0; i < len && i < 4u; ++i) {
        v |= (uint32_t)buf[i] << (8u * i);
    }
    if (o->type == SP_CO_REAL32) {
        fputs("DefaultValue=0\n", out);
    } else if (o->type == SP_CO_INTEGER8 || o->type == SP_CO_INTEGER16 ||
               o->type == SP_CO_INTEGER32) {
        int64_t s = (int64_t)v;
        uint32_t sign = 1u << (8u * len - 1u);
        if ((v & sign) != 0u) {
            s -= (int64_t)sign << 1;
        }
        fprintf(out, "DefaultValue=%" PRId64 "\n", s);
    } else {
        fprintf(out, "DefaultValue=0x%" PRIX32 "\n", v);
    }
}

static void put_entry(FILE *out, const sp_cia402_config_t *cfg, unsigned node_id, int n_masses,
                      const sp_co_object_t *o, int as_sub)
{
    uint8_t buf[SP_CO_VALUE_MAX];
    size_t len = 0u;

    if (as_sub) {
        fprintf(out, "\n[%04Xsub%X]\n", o->index, o->sub);
        if (o->numbered) {
            fprintf(out, "ParameterName=%s %u\n", o->name, o->sub);
        } else {
            fprintf(out, "ParameterName=%s\n", o->name);
        }
    } else {
        fprintf(out, "\n[%04X]\nParameterName=%s\n", o->index, o->name);
    }
    fprintf(out, "ObjectType=0x7\nDataType=0x%04X\nAccessType=%s\n", o->type,
            access_name(o->access));
    if (is_integer(o->type) && o->access == sp_co_access_rw) {
        if (o->low > type_min(o->type)) {
            fprintf(out, "LowLimit=%" PRId64 "\n", o->low);
        }
        if (o->high < type_max(o->type)) {
            fprintf(out, "HighLimit=%" PRId64 "\n", o->high);
        }
    }
    if (sp_cia402_default(cfg, node_id, n_masses, o->index, o->sub, buf, &len) == 0u) {
        put_default(out, o, buf, len);
    }
    fprintf(out, "PDOMapping=%d\n", o->pdo != 0u ? 1 : 0);
}

static void put_list(FILE *out, const char *name, int kind, int n_masses)
{
    size_t count = sp_cia402_object_count(n_masses);
    sp_co_object_t o;
    size_t i;
    unsigned n = 0u;
    int last = -1;

    for (i = 0; i < count; ++i) {
        (void)sp_cia402_object(n_masses, i, &o);
        if (section_kind(o.index) == kind && (int)o.index != last) {
            ++n;
            last = o.index;
        }
    }
    fprintf(out, "\n[%s]\nSupportedObjects=%u\n", name, n);
    n = 0u;
    last = -1;
    for (i = 0; i < count; ++i) {
        (void)sp_cia402_object(n_masses, i, &o);
        if (section_kind(o.index) == kind && (int)o.index != last) {
            fprintf(out, "%u=0x%04X\n", ++n, o.index);
            last = o.index;
        }
    }
}

int emu_eds_write(FILE *out, const sp_cia402_config_t *cfg, unsigned node_id, int n_masses,
                  const char *file_name)
{
    size_t count = sp_cia402_object_count(n_masses);
    sp_co_object_t o;
    size_t i;

    fprintf(out,
            "[FileInfo]\nFileName=%s\nFileVersion=1\nFileRevision=0\nEDSVersion=4.0\n"
            "Description=sixpole CiA 402 servo drive (torque modes), node %u, %d masses\n"
            "CreatedBy=sixpole-emu eds\n",
            file_name, node_id, n_masses);
    fprintf(out, "\n[DeviceInfo]\nVendorName=sixpole\nVendorNumber=0x0\n"
                 "ProductName=sixpole CiA 402 drive\nProductNumber=0x402\nRevisionNumber=0x1\n"
                 "OrderCode=\nBaudRate_10=1\nBaudRate_20=1\nBaudRate_50=1\nBaudRate_125=1\n"
                 "BaudRate_250=1\nBaudRate_500=1\nBaudRate_800=1\nBaudRate_1000=1\n"
                 "SimpleBootUpMaster=0\nSimpleBootUpSlave=1\nGranularity=8\n"
                 "DynamicChannelsSupported=0\nGroupMessaging=0\n");
    fprintf(out, "NrOfRXPDO=%d\nNrOfTXPDO=%d\nLSS_Supported=0\n", SP_CO_PDO_COUNT,
            SP_CO_PDO_COUNT);
    fprintf(out, "\n[DeviceComissioning]\nNodeID=%u\n", node_id);
    fprintf(out, "\n[DummyUsage]\nDummy0001=0\nDummy0002=0\nDummy0003=0\nDummy0004=0\n"
                 "Dummy0005=0\nDummy0006=0\nDummy0007=0\n");
    put_list(out, "MandatoryObjects", 0, n_masses);
    put_list(out, "OptionalObjects", 1, n_masses);
    put_list(out, "ManufacturerObjects", 2, n_masses);

    for (i = 0; i < count; ++i) {
        (void)sp_cia402_object(n_masses, i, &o);
        if (o.object_code == SP_CO_OBJ_VAR) {
            put_entry(out, cfg, node_id, n_masses, &o, 0);
            continue;
        }
        if (o.sub == 0u) {
            size_t j = i;
            unsigned subs = 0u;
            sp_co_object_t s;
            while (j < count && sp_cia402_object(n_masses, j, &s) == 0 && s.index == o.index) {
                ++subs;
                ++j;
            }
            fprintf(out, "\n[%04X]\nParameterName=%s\nObjectType=0x%X\nSubNumber=%u\n", o.index,
                    o.object_name, o.object_code, subs);
        }
        put_entry(out, cfg, node_id, n_masses, &o, 1);
    }
    return ferror(out) ? -1 : 0;
}
