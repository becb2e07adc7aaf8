#include "postgres_connection.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "ehatune/server/store_error.hpp"

namespace ehatune::server::detail::pg {

Param param(std::int64_t v) {
  return std::to_string(v);
}

Param param(std::uint64_t v) {
  return std::to_string(v);
}

Param param(double v) {
  if (std::isnan(v)) return std::string("NaN");
  if (std::isinf(v)) return std::string(v > 0 ? "Infinity" : "-Infinity");
  std::array<char, 64> buffer{};
  // The shortest text that reads back as exactly v.
  const auto [end, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), v);
  if (ec != std::errc()) throw std::logic_error("postgres: cannot format a double");
  return std::string(buffer.data(), end);
}

Param param(std::string_view v) {
  return std::string(v);
}

Param param(const char* v) {
  return std::string(v);
}

Param param(bool v) {
  return std::string(v ? "true" : "false");
}

Param optional_param(std::string_view v) {
  if (v.empty()) return std::nullopt;
  return std::string(v);
}

std::string Result::text(int row, int col) const {
  return std::string(PQgetvalue(r_, row, col), static_cast<std::size_t>(PQgetlength(r_, row, col)));
}

std::optional<std::string> Result::optional_text(int row, int col) const {
  if (is_null(row, col)) return std::nullopt;
  return text(row, col);
}

std::int64_t Result::integer(int row, int col) const {
  const char* v = PQgetvalue(r_, row, col);
  const char* end = v + PQgetlength(r_, row, col);
  std::int64_t out = 0;
  const auto [ptr, ec] = std::from_chars(v, end, out);
  if (ec != std::errc() || ptr != end) {
    throw std::runtime_error("postgres: expected an integer, got \"" + std::string(v, end) + "\"");
  }
  return out;
}

std::optional<std::int64_t> Result::optional_integer(int row, int col) const {
  if (is_null(row, col)) return std::nullopt;
  return integer(row, col);
}

double Result::real(int row, int col) const {
  const std::string v = text(row, col);
  if (v == "NaN") return std::nan("");
  if (v == "Infinity") return HUGE_VAL;
  if (v == "-Infinity") return -HUGE_VAL;
  double out = 0.0;
  const auto [ptr, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  if (ec != std::errc() || ptr != v.data() + v.size()) {
    throw std::runtime_error("postgres: expected a number, got \"" + v + "\"");
  }
  return out;
}

bool Result::boolean(int row, int col) const {
  return PQgetvalue(r_, row, col)[0] == 't';
}

std::size_t Result::affected() const {
  const char* n = PQcmdTuples(r_);
  return n[0] == '\0' ? 0 : static_cast<std::size_t>(std::strtoull(n, nullptr, 10));
}

std::string redact(std::string_view uri) {
  // scheme://[user[:password]@]host...
  const auto scheme = uri.find("://");
  if (scheme == std::string_view::npos) return std::string(uri);
  const auto authority = scheme + 3;
  const auto at = uri.find('@', authority);
  const auto slash = uri.find('/', authority);
  if (at == std::string_view::npos || (slash != std::string_view::npos && slash < at)) {
    return std::string(uri);
  }
  const auto colon = uri.find(':', authority);
  if (colon == std::string_view::npos || colon > at) return std::string(uri);
  return std::string(uri.substr(0, colon)) + std::string(uri.substr(at));
}

Connection::Connection(const ConnectOptions& options)
    : options_(options), where_(redact(options.uri)) {
  connect();
}

Connection::~Connection() {
  if (conn_) PQfinish(conn_);
}

void Connection::connect() {
  if (conn_) {
    PQfinish(conn_);
    conn_ = nullptr;
  }
  const auto ms = std::max<std::int64_t>(options_.network_timeout.count(), 1000);
  const std::string connect_timeout = std::to_string((ms + 999) / 1000);
  const std::string user_timeout = std::to_string(ms);
  std::vector<const char*> keys{"dbname",           "connect_timeout",     "keepalives",
                                "keepalives_idle",  "keepalives_interval", "keepalives_count",
                                "tcp_user_timeout", "application_name"};
  std::vector<const char*> values{
      options_.uri.c_str(), connect_timeout.c_str(),          "1", "1", "1", "3",
      user_timeout.c_str(), options_.application_name.c_str()};
  if (!options_.password.empty()) {
    keys.push_back("password");
    values.push_back(options_.password.c_str());
  }
  keys.push_back(nullptr);
  values.push_back(nullptr);
  conn_ = PQconnectdbParams(keys.data(), values.data(), /*expand_dbname=*/1);
  if (!conn_ || PQstatus(conn_) != CONNECTION_OK) {
    std::string message = conn_ ? PQerrorMessage(conn_) : "out of memory";
    while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) {
      message.pop_back();
    }
    throw StoreError(StoreError::Kind::unavailable,
                     "job database " + where_ + ": cannot connect: " + message);
  }
  // Notices (e.g. "relation already exists, skipping") are not the service's output.
  PQsetNoticeProcessor(
      conn_, [](void*, const char*) {}, nullptr);
  // Row locks are short; a lock held longer than this is a stuck peer, not a reason to hang.
  (void)exec("SET lock_timeout = '10s'");
  // A replica cut off in the middle of a transaction must not keep its row locks (which would
  // hide the job from every claim): the server ends such a session within about two network
  // timeouts, and probes a silent client as fast as the client probes it.
  (void)exec("SET idle_in_transaction_session_timeout = " + std::to_string(2 * ms));
  (void)exec("SET tcp_keepalives_idle = 1");
  (void)exec("SET tcp_keepalives_interval = 1");
  (void)exec("SET tcp_keepalives_count = 3");
}

void Connection::reset() {
  connect();
}

Result Connection::exec(std::string_view sql, const std::vector<Param>& params) {
  std::vector<const char*> values;
  values.reserve(params.size());
  for (const Param& p : params) values.push_back(p ? p->c_str() : nullptr);
  const std::string text(sql);
  PGresult* r = PQexecParams(conn_, text.c_str(), static_cast<int>(values.size()), nullptr,
                             values.data(), nullptr, nullptr, 0);
  const ExecStatusType status = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) raise(r, sql);
  return Result(r);
}

void Connection::raise(PGresult* r, std::string_view sql) {
  const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  const std::string sqlstate = state ? state : "";
  std::string message = r ? PQresultErrorMessage(r) : "";
  if (message.empty()) message = PQerrorMessage(conn_);
  while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) {
    message.pop_back();
  }
  if (r) PQclear(r);
  const std::string what = "job database " + where_ + ": " + message;
  using Kind = StoreError::Kind;
  if (PQstatus(conn_) != CONNECTION_OK || sqlstate.empty() || sqlstate.starts_with("08") ||
      sqlstate.starts_with("57P") || sqlstate == "53300") {
    throw StoreError(Kind::unavailable, what);
  }
  if (sqlstate.starts_with("53")) throw StoreError(Kind::full, what);  // disk full, out of memory
  if (sqlstate == "25006") throw StoreError(Kind::read_only, what);    // read-only transaction
  if (sqlstate == "40001" || sqlstate == "40P01" || sqlstate == "55P03" || sqlstate == "57014") {
    throw StoreError(Kind::busy, what);  // serialization, deadlock, lock or statement timeout
  }
  throw std::runtime_error(what + " (SQLSTATE " + sqlstate + ") in: " + std::string(sql));
}

Transaction::Transaction(Connection& c) : c_(c) {
  c_.exec("BEGIN");
}

Transaction::~Transaction() {
  if (done_ || !c_.ok()) return;
  PQclear(PQexec(c_.handle(), "ROLLBACK"));
}

void Transaction::commit() {
  c_.exec("COMMIT");
  done_ = true;
}

Pool::Pool(ConnectOptions options, std::size_t size)
    : options_(std::move(options)), free_slots_(size) {
  if (size == 0) throw std::invalid_argument("postgres: a pool needs at least one connection");
}

Pool::Lease Pool::acquire() {
  std::unique_ptr<Connection> c;
  {
    std::unique_lock lock(mutex_);
    freed_.wait(lock, [&] { return !idle_.empty() || free_slots_ > 0; });
    if (!idle_.empty()) {
      c = std::move(idle_.back());
      idle_.pop_back();
    } else {
      --free_slots_;
    }
  }
  try {
    if (!c) {
      c = std::make_unique<Connection>(options_);
    } else if (!c->ok()) {
      c->reset();
    }
  } catch (...) {
    {
      const std::lock_guard lock(mutex_);
      ++free_slots_;
    }
    freed_.notify_one();
    throw;
  }
  return Lease(*this, std::move(c));
}

void Pool::give_back(std::unique_ptr<Connection> c) {
  {
    const std::lock_guard lock(mutex_);
    if (c) {
      idle_.push_back(std::move(c));
    } else {
      ++free_slots_;
    }
  }
  freed_.notify_one();
}

}  // namespace ehatune::server::detail::pg
