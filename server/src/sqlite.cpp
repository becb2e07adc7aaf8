#include "sqlite.hpp"

#include <sqlite3.h>

#include <limits>

namespace ehatune::server {

std::string_view to_string(StoreError::Kind kind) {
  switch (kind) {
    case StoreError::Kind::unavailable:
      return "unavailable";
    case StoreError::Kind::read_only:
      return "read_only";
    case StoreError::Kind::full:
      return "full";
    case StoreError::Kind::corrupt:
      return "corrupt";
    case StoreError::Kind::busy:
      return "busy";
    case StoreError::Kind::in_use:
      return "in_use";
    case StoreError::Kind::incompatible:
      return "incompatible";
  }
  return "unknown";
}

}  // namespace ehatune::server

namespace ehatune::server::detail::sqlite {

StoreError::Kind error_kind(int rc) {
  switch (rc & 0xff) {
    case SQLITE_READONLY:
    case SQLITE_PERM:
      return StoreError::Kind::read_only;
    case SQLITE_FULL:
      return StoreError::Kind::full;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return StoreError::Kind::corrupt;
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return StoreError::Kind::busy;
    default:
      return StoreError::Kind::unavailable;
  }
}

namespace {
/// What a person can do about an error of this kind.
std::string_view hint(StoreError::Kind kind) {
  switch (kind) {
    case StoreError::Kind::read_only:
      return " (the file or its directory is not writable by this user: check owner and mode)";
    case StoreError::Kind::full:
      return " (the disk is full: free space, or delete old jobs with DELETE "
             "/v1/jobs/{id}?purge=true or a retention period)";
    case StoreError::Kind::corrupt:
      return " (the file is not an intact SQLite database; it was left untouched: restore a "
             "backup, or try `sqlite3 FILE .recover`)";
    case StoreError::Kind::busy:
      return " (another process holds a lock on it)";
    default:
      return "";
  }
}
}  // namespace

// ---------------------------------------------------------------------------------------------

Statement::Statement(Database& db, std::string_view sql) : db_(db), sql_(sql) {
  if (sql.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    db_.fail(SQLITE_TOOBIG, "preparing a statement");
  }
  const int rc =
      sqlite3_prepare_v2(db_.handle(), sql.data(), static_cast<int>(sql.size()), &stmt_, nullptr);
  if (rc != SQLITE_OK) db_.fail(rc, "preparing \"" + sql_ + "\"");
}

Statement::~Statement() {
  sqlite3_finalize(stmt_);
}

Statement& Statement::bind(int index, std::int64_t value) {
  const int rc = sqlite3_bind_int64(stmt_, index, value);
  if (rc != SQLITE_OK) db_.fail(rc, "binding a parameter");
  return *this;
}

Statement& Statement::bind(int index, double value) {
  const int rc = sqlite3_bind_double(stmt_, index, value);
  if (rc != SQLITE_OK) db_.fail(rc, "binding a parameter");
  return *this;
}

Statement& Statement::bind(int index, std::string_view text) {
  const int rc =
      sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  if (rc != SQLITE_OK) db_.fail(rc, "binding a parameter");
  return *this;
}

Statement& Statement::bind_null(int index) {
  const int rc = sqlite3_bind_null(stmt_, index);
  if (rc != SQLITE_OK) db_.fail(rc, "binding a parameter");
  return *this;
}

Statement& Statement::bind(int index, const std::optional<std::int64_t>& value) {
  return value ? bind(index, *value) : bind_null(index);
}

Statement& Statement::bind(int index, const std::optional<std::string>& text) {
  return text ? bind(index, std::string_view(*text)) : bind_null(index);
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_.fail(rc, "running \"" + sql_ + "\"");
}

void Statement::run() {
  while (step()) {
  }
}

bool Statement::is_null(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}

std::int64_t Statement::integer(int column) const {
  return sqlite3_column_int64(stmt_, column);
}

double Statement::real(int column) const {
  return sqlite3_column_double(stmt_, column);
}

std::string Statement::text(int column) const {
  const auto* p = sqlite3_column_text(stmt_, column);
  const int n = sqlite3_column_bytes(stmt_, column);
  if (!p) return {};
  return std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n));
}

std::optional<std::int64_t> Statement::optional_integer(int column) const {
  if (is_null(column)) return std::nullopt;
  return integer(column);
}

std::optional<std::string> Statement::optional_text(int column) const {
  if (is_null(column)) return std::nullopt;
  return text(column);
}

void Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

// ---------------------------------------------------------------------------------------------

Database::Database(std::string path, int flags) : path_(std::move(path)) {
  const int rc = sqlite3_open_v2(path_.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    // A handle is returned even on failure (unless out of memory); fail() reads its message.
    fail(rc, "opening it");
  }
  sqlite3_extended_result_codes(db_, 1);
}

Database::~Database() {
  cache_.clear();  // statements before the connection
  sqlite3_close(db_);
}

void Database::exec(std::string_view sql) {
  const std::string text(sql);
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &message);
  sqlite3_free(message);
  if (rc != SQLITE_OK) fail(rc, "running \"" + text + "\"");
}

std::optional<std::string> Database::scalar_text(std::string_view sql) {
  Statement s(*this, sql);
  if (!s.step()) return std::nullopt;
  return s.optional_text(0);
}

std::int64_t Database::scalar_integer(std::string_view sql) {
  Statement s(*this, sql);
  return s.step() ? s.integer(0) : 0;
}

Query Database::query(std::string_view sql) {
  auto it = cache_.find(sql);
  if (it == cache_.end()) {
    it = cache_.emplace(std::string(sql), std::make_unique<Statement>(*this, sql)).first;
  }
  return Query(*it->second);
}

std::int64_t Database::last_insert_rowid() const {
  return sqlite3_last_insert_rowid(db_);
}

int Database::changes() const {
  return sqlite3_changes(db_);
}

void Database::fail(int rc, std::string_view doing) const {
  const StoreError::Kind kind = error_kind(rc);
  std::string message = "job database " + path_ + ": " + (db_ ? sqlite3_errmsg(db_) : "error");
  const std::string generic = sqlite3_errstr(rc);
  if (message.find(generic) == std::string::npos) message += " (" + generic + ")";
  message += " while " + std::string(doing);
  message += hint(kind);
  throw StoreError(kind, message);
}

// ---------------------------------------------------------------------------------------------

Transaction::Transaction(Database& db) : db_(db) {
  db_.query("BEGIN IMMEDIATE")->run();
}

Transaction::~Transaction() {
  if (!open_) return;
  // After a failed statement SQLite may already have rolled back; ROLLBACK then fails harmlessly.
  sqlite3_exec(db_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  db_.query("COMMIT")->run();
  open_ = false;
}

}  // namespace ehatune::server::detail::sqlite
