/* The C interface (ehatune_client.h), exercised from C: create a client, submit a small job,
 * wait for it with a progress callback, read its result; a bad spec, an unknown job and a server
 * that is down come back as status codes with an error document.
 *
 * run_c_api_test(url) is called by test_c_api_driver.cpp, which starts the real service
 * in-process; it returns the number of failed checks and prints each on stderr. */

#include <stdio.h>
#include <string.h>

#include "ehatune/client/ehatune_client.h"

int run_c_api_test(const char* url, const char* down_url);

static int failures = 0;

#define CHECK(cond)                                                            \
  do {                                                                         \
    if (!(cond)) {                                                             \
      fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                              \
    }                                                                          \
  } while (0)

#define CHECK_CONTAINS(text, part)                                                   \
  do {                                                                               \
    if ((text) == NULL || strstr((text), (part)) == NULL) {                          \
      fprintf(stderr, "%s:%d: expected \"%s\" in: %s\n", __FILE__, __LINE__, (part), \
              (text) ? (text) : "(null)");                                           \
      ++failures;                                                                    \
    }                                                                                \
  } while (0)

struct progress_log {
  int calls;
  int last_iteration;
  int in_order;
};

static int on_progress(const char* iteration_json, void* user_data) {
  struct progress_log* log = (struct progress_log*)user_data;
  const char* at = strstr(iteration_json, "\"iteration\":");
  int iteration = -1;
  if (at != NULL) sscanf(at + strlen("\"iteration\":"), "%d", &iteration);
  if (iteration != log->last_iteration + 1) log->in_order = 0;
  log->last_iteration = iteration;
  ++log->calls;
  return 0; /* go on */
}

static int stop_at_once(const char* iteration_json, void* user_data) {
  (void)iteration_json;
  (void)user_data;
  return 1;
}

/* The value of "id" in a job document, copied into `id`. */
static void job_id(const char* job, char* id, size_t size) {
  const char* at = job ? strstr(job, "\"id\":\"") : NULL;
  id[0] = '\0';
  if (at == NULL) return;
  at += strlen("\"id\":\"");
  size_t n = 0;
  while (at[n] != '\0' && at[n] != '"' && n + 1 < size) {
    id[n] = at[n];
    ++n;
  }
  id[n] = '\0';
}

int run_c_api_test(const char* url, const char* down_url) {
  ehatune_client* client = NULL;
  char* out = NULL;
  char id[64];
  int status;

  CHECK(strcmp(ehatune_version(), "0.1.0") == 0);
  CHECK(strcmp(ehatune_status_name(EHATUNE_ERR_TRANSPORT), "transport") == 0);
  CHECK(ehatune_client_create("not a url", NULL, &client) == EHATUNE_ERR_INVALID_ARGUMENT);
  CHECK(client == NULL);
  CHECK(ehatune_client_create(url, "{\"nonsense\": 1}", &client) == EHATUNE_ERR_INVALID_ARGUMENT);
  CHECK(ehatune_client_create(url, "{\"timeout_seconds\": 20, \"jitter\": 0}", &client) ==
        EHATUNE_OK);
  if (client == NULL) return failures + 1;

  /* Submit, wait with progress, read the result. */
  status = ehatune_submit(client,
                          "{\"simulation\": {\"duration\": 0.05},"
                          " \"tuner\": {\"particles\": 4, \"iterations\": 5}}",
                          NULL, &out);
  CHECK(status == EHATUNE_OK);
  job_id(out, id, sizeof id);
  CHECK(strlen(id) > 0);
  ehatune_string_free(out);

  struct progress_log log = {0, 0, 1};
  status = ehatune_wait(client, id, 60.0, on_progress, &log, &out);
  CHECK(status == EHATUNE_OK);
  CHECK_CONTAINS(out, "\"status\":\"succeeded\"");
  ehatune_string_free(out);
  CHECK(log.calls == 5);
  CHECK(log.last_iteration == 5);
  CHECK(log.in_order);

  status = ehatune_result(client, id, &out);
  CHECK(status == EHATUNE_OK);
  CHECK_CONTAINS(out, "\"gains\":{");
  CHECK_CONTAINS(out, "\"kp\":");
  CHECK_CONTAINS(out, "\"metrics\":{");
  CHECK_CONTAINS(out, "\"evaluations\":20");
  ehatune_string_free(out);

  status = ehatune_get(client, id, &out);
  CHECK(status == EHATUNE_OK);
  CHECK_CONTAINS(out, "\"has_result\":true");
  ehatune_string_free(out);

  status = ehatune_history(client, id, 3, &out);
  CHECK(status == EHATUNE_OK);
  CHECK_CONTAINS(out, "\"iteration\":4");
  CHECK(strstr(out, "\"iteration\":3,") == NULL);
  ehatune_string_free(out);

  status = ehatune_list(client, "succeeded", 10, NULL, &out);
  CHECK(status == EHATUNE_OK);
  CHECK_CONTAINS(out, id);
  ehatune_string_free(out);
  CHECK(ehatune_list(client, "sleeping", 0, NULL, &out) == EHATUNE_ERR_INVALID_ARGUMENT);
  ehatune_string_free(out);

  /* Errors are documents: a bad spec names its path; an unknown job is a 404. */
  status = ehatune_submit(client, "{\"tuner\": {\"particles\": 0}}", "c-key-1", &out);
  CHECK(status == EHATUNE_ERR_HTTP);
  CHECK_CONTAINS(out, "\"kind\":\"http\"");
  CHECK_CONTAINS(out, "\"http_status\":400");
  CHECK_CONTAINS(out, "\"path\":\"/tuner/particles\"");
  ehatune_string_free(out);
  status = ehatune_submit(client, "{\"tuner\": ", NULL, &out);
  CHECK(status == EHATUNE_ERR_INVALID_ARGUMENT);
  CHECK_CONTAINS(out, "malformed");
  ehatune_string_free(out);
  status = ehatune_cancel(client, "job-999", &out);
  CHECK(status == EHATUNE_ERR_HTTP);
  CHECK_CONTAINS(out, "job_not_found");
  ehatune_string_free(out);
  CHECK(ehatune_get(NULL, id, &out) == EHATUNE_ERR_INVALID_ARGUMENT);
  ehatune_string_free(out);
  CHECK(ehatune_get(client, id, NULL) == EHATUNE_ERR_INVALID_ARGUMENT);

  /* A running job: the callback stops the wait (the job goes on), then cancel it. */
  status = ehatune_submit(client,
                          "{\"simulation\": {\"duration\": 0.1},"
                          " \"tuner\": {\"particles\": 4, \"iterations\": 2000}}",
                          NULL, &out);
  CHECK(status == EHATUNE_OK);
  job_id(out, id, sizeof id);
  ehatune_string_free(out);
  status = ehatune_wait(client, id, 30.0, stop_at_once, NULL, &out);
  CHECK(status == EHATUNE_ERR_INTERRUPTED);
  CHECK_CONTAINS(out, "\"kind\":\"interrupted\"");
  ehatune_string_free(out);
  status = ehatune_cancel(client, id, &out);
  CHECK(status == EHATUNE_OK);
  ehatune_string_free(out);
  status = ehatune_wait(client, id, 30.0, NULL, NULL, &out);
  CHECK(status == EHATUNE_OK);
  CHECK_CONTAINS(out, "\"status\":\"cancelled\"");
  ehatune_string_free(out);

  /* Synchronous runs. */
  status = ehatune_simulate(client, "{\"simulation\": {\"duration\": 0.05}}", &out);
  CHECK(status == EHATUNE_OK);
  CHECK_CONTAINS(out, "\"status\":\"ok\"");
  CHECK_CONTAINS(out, "\"samples\":50");
  ehatune_string_free(out);
  status = ehatune_ziegler_nichols(client, "{}", &out);
  CHECK(status == EHATUNE_OK);
  CHECK_CONTAINS(out, "\"found\":true");
  CHECK_CONTAINS(out, "\"ku\":");
  ehatune_string_free(out);
  ehatune_client_free(client);

  /* A server that is down: a transport error, quickly. */
  client = NULL;
  CHECK(ehatune_client_create(down_url, "{\"timeout_seconds\": 2, \"max_attempts\": 2}", &client) ==
        EHATUNE_OK);
  status = ehatune_get(client, "job-1", &out);
  CHECK(status == EHATUNE_ERR_TRANSPORT);
  CHECK_CONTAINS(out, "\"kind\":\"transport\"");
  CHECK_CONTAINS(out, "\"attempts\":2");
  ehatune_string_free(out);
  ehatune_client_free(client);
  ehatune_string_free(NULL);
  ehatune_client_free(NULL);
  return failures;
}
