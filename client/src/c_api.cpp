// The C interface (ehatune_client.h) over ehatune::client::Client. Nothing escapes: every
// exception becomes a status code and an error document.

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>

#include "ehatune/client/client.hpp"
#include "ehatune/client/ehatune_client.h"
#include "ehatune/wire/json_text.hpp"

using ehatune::client::Client;
using ehatune::client::ClientError;
using ehatune::client::ClientOptions;
using ehatune::client::ErrorKind;
using ehatune::client::Result;
using nlohmann::json;

struct ehatune_client {
  Client client;
};

namespace {

constexpr const char* kVersion = "0.1.0";

/// A malloc'ed copy (the caller frees it with ehatune_string_free), or nullptr.
char* duplicate(const std::string& s) {
  char* out = static_cast<char*>(std::malloc(s.size() + 1));
  if (out != nullptr) std::memcpy(out, s.c_str(), s.size() + 1);
  return out;
}

std::string dump(const json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

int status_of(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::transport:
      return EHATUNE_ERR_TRANSPORT;
    case ErrorKind::http:
      return EHATUNE_ERR_HTTP;
    case ErrorKind::protocol:
      return EHATUNE_ERR_PROTOCOL;
    case ErrorKind::timeout:
      return EHATUNE_ERR_TIMEOUT;
    case ErrorKind::interrupted:
      return EHATUNE_ERR_INTERRUPTED;
  }
  return EHATUNE_ERR_INTERNAL;
}

std::string error_document(const std::string& kind, int http_status, const std::string& code,
                           const std::string& message, const std::string& path, int attempts) {
  json e{{"kind", kind}, {"http_status", http_status}, {"code", code}, {"message", message},
         {"path", path}, {"attempts", attempts}};
  return dump(json{{"error", e}});
}

/// Stores the error document in *out and returns the status.
int fail(char** out, int status, const std::string& code, const std::string& message,
         const std::string& path = "") {
  if (out != nullptr) {
    *out = duplicate(error_document(ehatune_status_name(status), 0, code, message, path, 0));
  }
  return status;
}

int fail(char** out, const ClientError& e) {
  if (out != nullptr) {
    *out = duplicate(error_document(std::string(to_string(e.kind)), e.http_status, e.code,
                                    e.message, e.path, e.attempts));
  }
  return status_of(e.kind);
}

template <class T>
int answer(char** out, const Result<T>& r) {
  if (!r) return fail(out, r.error());
  *out = duplicate(dump(r.value().raw));
  return *out != nullptr ? EHATUNE_OK : EHATUNE_ERR_INTERNAL;
}

/// Runs `body` with the common checks; exceptions become EHATUNE_ERR_INTERNAL.
template <class Body>
int guarded(char** out, Body&& body) {
  if (out == nullptr) return EHATUNE_ERR_INVALID_ARGUMENT;
  *out = nullptr;
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return EHATUNE_ERR_INTERNAL;  // no memory for a message either
  } catch (const std::exception& e) {
    return fail(out, EHATUNE_ERR_INTERNAL, "internal", e.what());
  } catch (...) {
    return fail(out, EHATUNE_ERR_INTERNAL, "internal", "unknown exception");
  }
}

/// Parses caller-supplied JSON text; an error document names the byte position.
bool parse_input(const char* text, const char* what, json& into, char** out, int& status) {
  if (text == nullptr) {
    status =
        fail(out, EHATUNE_ERR_INVALID_ARGUMENT, "null_argument", std::string(what) + " is NULL");
    return false;
  }
  try {
    into = ehatune::wire::parse_json_text(text);
    return true;
  } catch (const ehatune::wire::SpecError& e) {
    status = fail(out, EHATUNE_ERR_INVALID_ARGUMENT, e.code(), std::string(what) + ": " + e.what(),
                  e.path());
    return false;
  }
}

#define EHATUNE_REQUIRE(cond, name)                                                                \
  do {                                                                                             \
    if (!(cond)) return fail(out, EHATUNE_ERR_INVALID_ARGUMENT, "null_argument", name " is NULL"); \
  } while (false)

double seconds_option(const json& o, const char* key, double fallback) {
  if (!o.contains(key)) return fallback;
  const json& v = o.at(key);
  if (!v.is_number() || v.get<double>() <= 0) {
    throw std::invalid_argument(std::string(key) + " must be a positive number");
  }
  return v.get<double>();
}

std::chrono::milliseconds ms(double s) {
  return std::chrono::milliseconds(static_cast<std::int64_t>(s * 1000.0 + 0.5));
}

}  // namespace

extern "C" {

const char* ehatune_version(void) {
  return kVersion;
}

const char* ehatune_status_name(int status) {
  switch (status) {
    case EHATUNE_OK:
      return "ok";
    case EHATUNE_ERR_INVALID_ARGUMENT:
      return "invalid_argument";
    case EHATUNE_ERR_TRANSPORT:
      return "transport";
    case EHATUNE_ERR_HTTP:
      return "http";
    case EHATUNE_ERR_PROTOCOL:
      return "protocol";
    case EHATUNE_ERR_TIMEOUT:
      return "timeout";
    case EHATUNE_ERR_INTERRUPTED:
      return "interrupted";
    case EHATUNE_ERR_INTERNAL:
      return "internal";
    default:
      return "unknown";
  }
}

int ehatune_client_create(const char* url, const char* options_json, ehatune_client** out) {
  if (out == nullptr) return EHATUNE_ERR_INVALID_ARGUMENT;
  *out = nullptr;
  if (url == nullptr) return EHATUNE_ERR_INVALID_ARGUMENT;
  try {
    ClientOptions options;
    if (options_json != nullptr) {
      const json o = ehatune::wire::parse_json_text(options_json);
      if (!o.is_object()) return EHATUNE_ERR_INVALID_ARGUMENT;
      for (const auto& item : o.items()) {
        const std::string& key = item.key();
        static const char* const kKnown[] = {"timeout_seconds",     "connect_timeout_seconds",
                                             "max_attempts",        "initial_backoff_seconds",
                                             "max_backoff_seconds", "jitter",
                                             "bearer_token"};
        bool known = false;
        for (const char* k : kKnown) known = known || key == k;
        if (!known) return EHATUNE_ERR_INVALID_ARGUMENT;
      }
      options.timeout = ms(seconds_option(o, "timeout_seconds", 30.0));
      options.connect_timeout = ms(seconds_option(o, "connect_timeout_seconds", 5.0));
      options.retry.initial_backoff = ms(seconds_option(o, "initial_backoff_seconds", 0.2));
      options.retry.max_backoff = ms(seconds_option(o, "max_backoff_seconds", 5.0));
      if (o.contains("max_attempts")) {
        if (!o.at("max_attempts").is_number_integer() || o.at("max_attempts").get<int>() < 1) {
          return EHATUNE_ERR_INVALID_ARGUMENT;
        }
        options.retry.max_attempts = o.at("max_attempts").get<int>();
      }
      if (o.contains("jitter")) {
        if (!o.at("jitter").is_number() || o.at("jitter").get<double>() < 0) {
          return EHATUNE_ERR_INVALID_ARGUMENT;
        }
        options.retry.jitter = o.at("jitter").get<double>();
      }
      if (o.contains("bearer_token")) {
        if (!o.at("bearer_token").is_string()) return EHATUNE_ERR_INVALID_ARGUMENT;
        options.bearer_token = o.at("bearer_token").get<std::string>();
      }
    }
    *out = new ehatune_client{Client(url, std::move(options))};
    return EHATUNE_OK;
  } catch (const std::bad_alloc&) {
    return EHATUNE_ERR_INTERNAL;
  } catch (const std::exception&) {
    return EHATUNE_ERR_INVALID_ARGUMENT;  // a bad URL, bad options JSON or a bad value
  }
}

void ehatune_client_free(ehatune_client* client) {
  delete client;
}

void ehatune_string_free(char* text) {
  std::free(text);
}

int ehatune_submit(ehatune_client* client, const char* spec_json, const char* idempotency_key,
                   char** out) {
  return guarded(out, [&] {
    EHATUNE_REQUIRE(client, "client");
    json spec;
    int status = EHATUNE_OK;
    if (!parse_input(spec_json, "spec_json", spec, out, status)) return status;
    ehatune::client::SubmitOptions options;
    if (idempotency_key != nullptr) options.idempotency_key = idempotency_key;
    return answer(out, client->client.submit(spec, options));
  });
}

int ehatune_get(ehatune_client* client, const char* id, char** out) {
  return guarded(out, [&] {
    EHATUNE_REQUIRE(client, "client");
    EHATUNE_REQUIRE(id, "id");
    return answer(out, client->client.get(id));
  });
}

int ehatune_list(ehatune_client* client, const char* status, size_t limit, const char* cursor,
                 char** out) {
  return guarded(out, [&] {
    EHATUNE_REQUIRE(client, "client");
    ehatune::client::ListQuery q;
    if (status != nullptr) {
      q.status = ehatune::client::job_state_from_string(status);
      if (!q.status) {
        return fail(out, EHATUNE_ERR_INVALID_ARGUMENT, "invalid_value",
                    std::string("unknown job status \"") + status + "\"");
      }
    }
    if (limit > 0) q.limit = limit;
    if (cursor != nullptr) q.cursor = cursor;
    return answer(out, client->client.list(q));
  });
}

int ehatune_history(ehatune_client* client, const char* id, size_t since, char** out) {
  return guarded(out, [&] {
    EHATUNE_REQUIRE(client, "client");
    EHATUNE_REQUIRE(id, "id");
    return answer(out, client->client.history(id, since));
  });
}

int ehatune_result(ehatune_client* client, const char* id, char** out) {
  return guarded(out, [&] {
    EHATUNE_REQUIRE(client, "client");
    EHATUNE_REQUIRE(id, "id");
    return answer(out, client->client.result(id));
  });
}

int ehatune_cancel(ehatune_client* client, const char* id, char** out) {
  return guarded(out, [&] {
    EHATUNE_REQUIRE(client, "client");
    EHATUNE_REQUIRE(id, "id");
    return answer(out, client->client.cancel(id));
  });
}

int ehatune_simulate(ehatune_client* client, const char* spec_json, char** out) {
  return guarded(out, [&] {
    EHATUNE_REQUIRE(client, "client");
    json spec;
    int status = EHATUNE_OK;
    if (!parse_input(spec_json, "spec_json", spec, out, status)) return status;
    return answer(out, client->client.simulate(spec));
  });
}

int ehatune_ziegler_nichols(ehatune_client* client, const char* spec_json, char** out) {
  return guarded(out, [&] {
    EHATUNE_REQUIRE(client, "client");
    json spec;
    int status = EHATUNE_OK;
    if (!parse_input(spec_json, "spec_json", spec, out, status)) return status;
    // The ZN result has no `raw`: answer with the server's document as the typed call read it.
    const Result<json> r = client->client.request("POST", "/v1/ziegler-nichols", spec);
    if (!r) return fail(out, r.error());
    *out = duplicate(dump(r.value()));
    return *out != nullptr ? EHATUNE_OK : EHATUNE_ERR_INTERNAL;
  });
}

int ehatune_wait(ehatune_client* client, const char* id, double timeout_seconds,
                 ehatune_progress_fn progress, void* user_data, char** out) {
  return guarded(out, [&] {
    EHATUNE_REQUIRE(client, "client");
    EHATUNE_REQUIRE(id, "id");
    std::atomic<bool> stop{false};
    ehatune::client::WaitOptions options;
    if (timeout_seconds > 0) options.timeout = ms(timeout_seconds);
    options.should_stop = [&stop] { return stop.load(); };
    if (progress != nullptr) {
      options.on_progress = [&](const ehatune::client::IterationProgress& p) {
        if (stop) return;
        json j = p.raw;
        j["total_iterations"] = p.total_iterations;
        if (progress(dump(j).c_str(), user_data) != 0) stop = true;
      };
    }
    return answer(out, client->client.wait(id, options));
  });
}

}  // extern "C"
