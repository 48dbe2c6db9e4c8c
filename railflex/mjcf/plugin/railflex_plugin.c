/* railflex vehicle plugin: a railflex vehicle's own forces inside MuJoCo's step.

   A MuJoCo engine plugin (passive-force and sensor capabilities) built by
   railflex.mjcf.plugin_export for one exported vehicle.  It carries no physics of its own:
   the force laws are railflex's compiled kernels (the same machine code the native step of
   railflex.mjcf.native runs), emitted as object files and linked in; this file only

   - maps the vehicle's data file (tables, states, controller) privately into every mjData
     (copy-on-write: pages a run writes are copied, read-only tables stay shared), and
     relocates the addresses recorded in it (arrays, kernel functions, mjData field offsets);
   - calls the passive entry in mj_passive (every railflex force added to qfrc_passive) and
     the sensor entry at the acceleration stage (the floor points' accelerations);
   - restores the data file's initial state on mj_resetData and whenever time goes
     backwards (a new run from a set state), so each mjData is an independent run.

   The generated header railflex_plugin_gen.h names the plugin and lists the functions. */

#define _GNU_SOURCE
#include <dlfcn.h>
#include <fcntl.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <mujoco/mujoco.h>

#include "railflex_plugin_gen.h"

#define RF_HIDDEN __attribute__((visibility("hidden")))
#define RF_MAGIC 0x3130305058464c52LL /* "RFLXP001" */
#define RF_HEADER_WORDS 8

typedef void (*rf_passive_fn)(int64_t ctx, int64_t d);
typedef void (*rf_sensor_fn)(int64_t ctx, int64_t d, int64_t out);

typedef struct {
  char path[4096];
  int64_t size;
  void* base;
  double last_time;
  int started;
  int warned_flags; /* run-flag bits already reported for this mapping */
} rf_state;

static const char* const rf_attributes[] = {"data", "dir", "nfloor", "timestep"};

/* --- stand-ins for the runtime symbols of the compiled kernels' error paths -----------------
   The kernels are compiled by numba; only their exception and reference-counting paths refer
   to the Python C API and numba's helpers.  They never run in a successful step (the kernels
   work on borrowed arrays and raise nothing); should one run, the step's forces are flagged
   and a MuJoCo warning is issued instead of a Python error. */
RF_HIDDEN __thread int rf_kernel_error = 0;
RF_HIDDEN void* PyExc_RuntimeError = 0;
RF_HIDDEN void* PyExc_StopIteration = 0;
RF_HIDDEN void* PyExc_SystemError = 0;
RF_HIDDEN void* PyExc_ZeroDivisionError = 0;
RF_HIDDEN void* PyExc_ValueError = 0;
RF_HIDDEN void* PyExc_IndexError = 0;
/* numba's run-time allocation (scratch arrays of a kernel): its MemInfo layout */
typedef struct {
  size_t refct;
  void (*dtor)(void* data, size_t size, void* info);
  void* dtor_info;
  void* data;
  size_t size;
  void* external_allocator;
} rf_meminfo;
RF_HIDDEN void* NRT_MemInfo_alloc_aligned(size_t size, unsigned align) {
  if (align < 8) align = 8;
  char* block = (char*)malloc(sizeof(rf_meminfo) + size + align);
  if (!block) {
    rf_kernel_error = 1;
    return 0;
  }
  rf_meminfo* mi = (rf_meminfo*)block;
  uintptr_t data = ((uintptr_t)(block + sizeof(rf_meminfo)) + align - 1) & ~((uintptr_t)align - 1);
  mi->refct = 1;
  mi->dtor = 0; /* the data lives in the MemInfo's own block */
  mi->dtor_info = 0;
  mi->data = (void*)data;
  mi->size = size;
  mi->external_allocator = 0;
  return mi;
}
RF_HIDDEN void NRT_MemInfo_call_dtor(void* p) {
  rf_meminfo* mi = (rf_meminfo*)p;
  if (!mi) return;
  if (mi->dtor) mi->dtor(mi->data, mi->size, mi->dtor_info);
  free(mi);
}
RF_HIDDEN void NRT_Free(void* p) { free(p); }
RF_HIDDEN void* PyBytes_FromStringAndSize(const char* s, long n) { (void)s; (void)n; rf_kernel_error = 1; return 0; }
RF_HIDDEN void* PyUnicode_FromString(const char* s) { (void)s; rf_kernel_error = 1; return 0; }
RF_HIDDEN void PyErr_Clear(void) {}
RF_HIDDEN void PyErr_SetNone(void* e) { (void)e; rf_kernel_error = 1; }
RF_HIDDEN void PyErr_SetString(void* e, const char* s) { (void)e; (void)s; rf_kernel_error = 1; }
RF_HIDDEN void PyErr_WriteUnraisable(void* o) { (void)o; rf_kernel_error = 1; }
RF_HIDDEN void Py_DecRef(void* o) { (void)o; }
RF_HIDDEN void Py_IncRef(void* o) { (void)o; }
RF_HIDDEN void numba_do_raise(void* e) { (void)e; rf_kernel_error = 1; }
RF_HIDDEN int numba_gil_ensure(void* s) { (void)s; return 0; }
RF_HIDDEN void numba_gil_release(void* s) { (void)s; }
RF_HIDDEN void* numba_runtime_build_excinfo_struct(void* a, void* b) { (void)a; (void)b; rf_kernel_error = 1; return 0; }
RF_HIDDEN void* numba_unpickle(const char* s, int n, const char* h) { (void)s; (void)n; (void)h; rf_kernel_error = 1; return 0; }

/* mjData fields whose byte offsets the kernels read (order: railflex.mjcf.plugin_export) */
static int64_t rf_data_field(int64_t k) {
  switch (k) {
    case 0: return (int64_t)offsetof(mjData, time);
    case 1: return (int64_t)offsetof(mjData, qpos);
    case 2: return (int64_t)offsetof(mjData, qvel);
    case 3: return (int64_t)offsetof(mjData, xpos);
    case 4: return (int64_t)offsetof(mjData, xmat);
    case 5: return (int64_t)offsetof(mjData, qfrc_passive);
    case 6: return (int64_t)offsetof(mjData, userdata);
    case 7: return (int64_t)offsetof(mjData, qacc);
    default: return -1;
  }
}

/* apply the relocation table of the mapped file at s->base; 0 on success */
static int rf_relocate(rf_state* s) {
  int64_t* w = (int64_t*)s->base;
  int64_t n = w[2];
  const int64_t* rel = (const int64_t*)((const char*)s->base + w[3]);
  for (int64_t i = 0; i < n; i++) {
    int64_t where = rel[4 * i], kind = rel[4 * i + 1], target = rel[4 * i + 2];
    if (where < 0 || where + 8 > s->size) return -1;
    int64_t* slot = (int64_t*)((char*)s->base + where);
    if (kind == 0) {
      if (target < 0 || target > s->size) return -1;
      *slot = (int64_t)((char*)s->base + target);
    } else if (kind == 1) {
      if (target < 0 || target >= RAILFLEX_N_FUNCS) return -1;
      *slot = (int64_t)rf_functions[target];
    } else if (kind == 2) {
      int64_t off = rf_data_field(target);
      if (off < 0) return -1;
      *slot = off;
    } else {
      return -1;
    }
  }
  return 0;
}

/* map the data file afresh (private copy-on-write) and relocate it; optionally copy the
   current contents of another mapping first (mj_copyData); 0 on success */
static int rf_map(rf_state* s, const rf_state* copy_from) {
  if (s->base) {
    munmap(s->base, (size_t)s->size);
    s->base = 0;
  }
  int fd = open(s->path, O_RDONLY);
  if (fd < 0) return -1;
  struct stat st;
  if (fstat(fd, &st) != 0 || st.st_size < 8 * RF_HEADER_WORDS) {
    close(fd);
    return -1;
  }
  void* p = mmap(0, (size_t)st.st_size, PROT_READ | PROT_WRITE, MAP_PRIVATE, fd, 0);
  close(fd);
  if (p == MAP_FAILED) return -1;
  s->base = p;
  s->size = (int64_t)st.st_size;
  int64_t* w = (int64_t*)p;
  if (w[0] != RF_MAGIC || w[1] != s->size || w[7] != RAILFLEX_DATA_HASH) return -2;
  if (copy_from && copy_from->base && copy_from->size == s->size) memcpy(p, copy_from->base, (size_t)s->size);
  if (rf_relocate(s) != 0) return -3;
  s->started = copy_from ? copy_from->started : 0;
  s->last_time = copy_from ? copy_from->last_time : 0.0;
  s->warned_flags = copy_from ? copy_from->warned_flags : 0;
  return 0;
}

static void rf_map_or_warn(rf_state* s, const rf_state* copy_from) {
  int rc = rf_map(s, copy_from);
  if (rc == -1) mju_warning("railflex plugin: cannot map the data file '%s'", s->path);
  if (rc == -2) mju_warning("railflex plugin: '%s' is not this plugin's data file (other export?)", s->path);
  if (rc == -3) mju_warning("railflex plugin: damaged relocation table in '%s'", s->path);
}

static int rf_find_path(const mjModel* m, int instance, char* out, size_t n) {
  const char* data = mj_getPluginConfig(m, instance, "data");
  const char* dir = mj_getPluginConfig(m, instance, "dir");
  if (!data || !*data) return -1;
  if (data[0] == '/') {
    snprintf(out, n, "%s", data);
    return access(out, R_OK) == 0 ? 0 : -1;
  }
  Dl_info info; /* beside this library first: the export folder can be moved as a whole */
  if (dladdr((void*)&rf_find_path, &info) && info.dli_fname) {
    const char* slash = strrchr(info.dli_fname, '/');
    if (slash) {
      snprintf(out, n, "%.*s/%s", (int)(slash - info.dli_fname), info.dli_fname, data);
      if (access(out, R_OK) == 0) return 0;
    }
  }
  if (dir && *dir) {
    snprintf(out, n, "%s/%s", dir, data);
    if (access(out, R_OK) == 0) return 0;
  }
  const char* env = getenv("RAILFLEX_PLUGIN_DATA_DIR");
  if (env && *env) {
    snprintf(out, n, "%s/%s", env, data);
    if (access(out, R_OK) == 0) return 0;
  }
  snprintf(out, n, "%s", data);
  return access(out, R_OK) == 0 ? 0 : -1;
}

static int rf_nstate(const mjModel* m, int instance) {
  (void)m; (void)instance;
  return 0;
}

static int rf_nsensordata(const mjModel* m, int instance, int sensor_id) {
  (void)sensor_id;
  const char* nf = mj_getPluginConfig(m, instance, "nfloor");
  return nf ? 3 * atoi(nf) : 0;
}

static int rf_init(const mjModel* m, mjData* d, int instance) {
  rf_state* s = (rf_state*)calloc(1, sizeof(rf_state));
  if (!s) return -1;
  if (rf_find_path(m, instance, s->path, sizeof(s->path)) != 0) {
    mju_warning("railflex plugin: data file '%s' not found (beside the plugin library, in config 'dir', "
                "in $RAILFLEX_PLUGIN_DATA_DIR or the working folder)",
                mj_getPluginConfig(m, instance, "data"));
    free(s);
    return -1;
  }
  /* the export belongs to its time step (tabulated inputs, step-matched modal mass and
     damping, implicit damping folded into the armature): another step is refused */
  const char* ts = mj_getPluginConfig(m, instance, "timestep");
  if (ts && *ts) {
    double dt = strtod(ts, NULL);
    double err = m->opt.timestep - dt;
    if (err < 0) err = -err;
    if (!(dt > 0) || err > 1e-12 * dt) {
      mju_warning("railflex plugin: the model's timestep %.17g s is not the exported %.17g s (the "
                  "tabulated inputs and the modal mass and damping belong to it): export again at "
                  "the step wanted", m->opt.timestep, dt);
      free(s);
      return -1;
    }
  }
  rf_map_or_warn(s, 0);
  if (!s->base) {
    free(s);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t)s;
  return 0;
}

static void rf_destroy(mjData* d, int instance) {
  rf_state* s = (rf_state*)d->plugin_data[instance];
  if (s) {
    if (s->base) munmap(s->base, (size_t)s->size);
    free(s);
  }
  d->plugin_data[instance] = 0;
}

static void rf_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  (void)m;
  const rf_state* from = (const rf_state*)src->plugin_data[instance];
  rf_state* s = (rf_state*)calloc(1, sizeof(rf_state));
  if (!s || !from) {
    free(s);
    dest->plugin_data[instance] = 0;
    return;
  }
  memcpy(s->path, from->path, sizeof(s->path));
  rf_map_or_warn(s, from);
  dest->plugin_data[instance] = (uintptr_t)s;
}

static void rf_reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
  (void)m; (void)plugin_state; (void)instance;
  rf_state* s = (rf_state*)plugin_data;
  if (s) rf_map_or_warn(s, 0);
}

static void rf_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  rf_state* s = (rf_state*)d->plugin_data[instance];
  if (!s || !s->base) return;
  const int64_t* w = (const int64_t*)s->base;
  int64_t root = (int64_t)((const char*)s->base + w[4]);
  if (capability_bit & mjPLUGIN_PASSIVE) {
    if (s->started && d->time < s->last_time) {
      rf_map_or_warn(s, 0); /* a new run from a set state: initial tables and states */
      if (!s->base) return;
      w = (const int64_t*)s->base;
      root = (int64_t)((const char*)s->base + w[4]);
    }
    s->started = 1;
    s->last_time = d->time;
    rf_kernel_error = 0;
    ((rf_passive_fn)rf_functions[0])(root, (int64_t)d);
    if (rf_kernel_error) mju_warning("railflex plugin: a compiled kernel failed at t = %g s", d->time);
    int64_t fi = w[6]; /* the run flags (past the tabulated inputs, controller exhausted): say so once */
    if (fi >= 0 && fi < m->nuserdata) {
      int flags = (int)d->userdata[fi];
      if (flags & ~s->warned_flags) {
        mju_warning("railflex plugin: run flags %d at t = %g s (1: past the tabulated track input, the last row "
                    "held; 2: controller calls exhausted, voltages held; manifest.json 'flags')", flags, d->time);
        s->warned_flags |= flags;
      }
    }
  }
  if (capability_bit & mjPLUGIN_SENSOR) {
    for (int i = 0; i < m->nsensor; i++) {
      if (m->sensor_type[i] == mjSENS_PLUGIN && m->sensor_plugin[i] == instance) {
        ((rf_sensor_fn)rf_functions[1])(root, (int64_t)d, (int64_t)(d->sensordata + m->sensor_adr[i]));
      }
    }
  }
}

mjPLUGIN_LIB_INIT(railflex_vehicle) {
  mjpPlugin p;
  mjp_defaultPlugin(&p);
  p.name = RAILFLEX_PLUGIN_NAME;
  p.capabilityflags = mjPLUGIN_PASSIVE | mjPLUGIN_SENSOR;
  p.needstage = mjSTAGE_ACC;
  p.nattribute = (int)(sizeof(rf_attributes) / sizeof(rf_attributes[0]));
  p.attributes = rf_attributes;
  p.nstate = rf_nstate;
  p.nsensordata = rf_nsensordata;
  p.init = rf_init;
  p.destroy = rf_destroy;
  p.copy = rf_copy;
  p.reset = rf_reset;
  p.compute = rf_compute;
  mjp_registerPlugin(&p);
}
