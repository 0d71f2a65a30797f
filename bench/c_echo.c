/* The floor under a controller on this machine: a C thread answers every state at once
(bench/c_echo.py).

It waits on one rcl subscription (the caller's, of /joint_states) in an rcl wait set of its own,
takes each message serialized with its message info, answers it with the same serialized command
on the caller's rcl publisher, and notes five times per state: its stamp (the header's, CDR),
when the driver's middleware wrote it and when this process's middleware had it (rmw's message
info), when this thread had it and when its answer went out (CLOCK_REALTIME, the stamps' clock
on one machine). No interpreter, no law, no decoding beyond the stamp: what a controller's
answer cannot beat here. One thread starts and reads it; the records are read after stop.
*/
#define _GNU_SOURCE
#include <pthread.h>
#include <sched.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rcl/publisher.h"
#include "rcl/subscription.h"
#include "rcl/wait.h"

#define FIELDS 5 /* stamp, written, delivered, received, published [ns] */

typedef struct {
  const rcl_subscription_t *subscription;
  const rcl_publisher_t *publisher;
  rcl_wait_set_t wait_set;
  rcl_serialized_message_t command, state;
  pthread_t thread;
  volatile int stopping;
  int realtime;
  int64_t capacity, count; /* records: count <= capacity, FIELDS each */
  int64_t *records;
} fjr_echo;

static int64_t realtime_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_REALTIME, &t);
  return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

static int64_t stamp_of(const rcl_serialized_message_t *m) {
  int32_t sec;
  uint32_t nanosec;
  if (m->buffer_length < 12) return 0;
  memcpy(&sec, m->buffer + 4, 4); /* after the 4-byte encapsulation: header.stamp */
  memcpy(&nanosec, m->buffer + 8, 4);
  return (int64_t)sec * 1000000000LL + nanosec;
}

static void answer_taken(fjr_echo *e) {
  rmw_message_info_t info = rmw_get_zero_initialized_message_info();
  while (rcl_take_serialized_message(e->subscription, &e->state, &info, NULL) == RCL_RET_OK) {
    int64_t received = realtime_ns();
    rcl_publish_serialized_message(e->publisher, &e->command, NULL);
    int64_t published = realtime_ns();
    if (e->count < e->capacity) {
      int64_t *r = e->records + FIELDS * e->count;
      r[0] = stamp_of(&e->state);
      r[1] = info.source_timestamp;
      r[2] = info.received_timestamp;
      r[3] = received;
      r[4] = published;
      __atomic_store_n(&e->count, e->count + 1, __ATOMIC_RELEASE);
    }
  }
}

static void *run(void *arg) {
  fjr_echo *e = arg;
  while (!e->stopping) {
    rcl_wait_set_clear(&e->wait_set);
    rcl_wait_set_add_subscription(&e->wait_set, e->subscription, NULL);
    if (rcl_wait(&e->wait_set, RCL_MS_TO_NS(100)) != RCL_RET_OK) continue;
    if (e->wait_set.subscriptions[0]) answer_taken(e);
  }
  return NULL;
}

/* An echo on `subscription` and `publisher` (rcl pointers that outlive it) in `context`,
   answering with the `length` bytes `command`, keeping up to `capacity` records, its thread at
   SCHED_FIFO `priority` if > 0 and allowed; NULL if it could not start. */
fjr_echo *fjr_echo_new(const void *context, const void *subscription, const void *publisher,
                       const uint8_t *command, size_t length, int64_t capacity, int priority) {
  fjr_echo *e = calloc(1, sizeof *e);
  if (!e) return NULL;
  rcutils_allocator_t allocator = rcutils_get_default_allocator();
  e->subscription = subscription;
  e->publisher = publisher;
  e->capacity = capacity;
  e->records = calloc((size_t)(FIELDS * capacity), sizeof(int64_t));
  e->wait_set = rcl_get_zero_initialized_wait_set();
  e->command = rmw_get_zero_initialized_serialized_message();
  e->state = rmw_get_zero_initialized_serialized_message();
  if (!e->records ||
      rcl_wait_set_init(&e->wait_set, 1, 0, 0, 0, 0, 0, (rcl_context_t *)context, allocator) ||
      rmw_serialized_message_init(&e->command, length, &allocator) ||
      rmw_serialized_message_init(&e->state, 4096, &allocator)) {
    free(e->records);
    free(e);
    return NULL;
  }
  memcpy(e->command.buffer, command, length);
  e->command.buffer_length = length;
  if (pthread_create(&e->thread, NULL, run, e) != 0) {
    rcl_wait_set_fini(&e->wait_set);
    free(e->records);
    free(e);
    return NULL;
  }
  if (priority > 0) {
    struct sched_param param = {.sched_priority = priority};
    e->realtime = pthread_setschedparam(e->thread, SCHED_FIFO, &param) == 0;
  }
  pthread_setname_np(e->thread, "fjr-echo");
  return e;
}

int fjr_echo_realtime(const fjr_echo *e) { return e->realtime; }

int64_t fjr_echo_count(const fjr_echo *e) { return __atomic_load_n(&e->count, __ATOMIC_ACQUIRE); }

/* Stop and join the thread; then `records` (FIELDS × count int64) may be read. */
const int64_t *fjr_echo_stop(fjr_echo *e) {
  e->stopping = 1;
  pthread_join(e->thread, NULL);
  return e->records;
}

/* Free a stopped echo. */
void fjr_echo_free(fjr_echo *e) {
  rcl_wait_set_fini(&e->wait_set);
  rmw_serialized_message_fini(&e->command);
  rmw_serialized_message_fini(&e->state);
  free(e->records);
  free(e);
}
