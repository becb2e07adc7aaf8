#pragma once
// A small RAII layer over the SQLite C API for the job store: a connection, prepared statements
// (cached per connection, reset when a use ends), and transactions that roll back unless
// committed. Every failure becomes a StoreError whose kind says what went wrong (read-only,
// full, corrupt, busy, ...) and whose message names the database and what was being done.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "ehatune/server/store_error.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace ehatune::server::detail::sqlite {

/// The StoreError kind of an SQLite result code (primary or extended).
[[nodiscard]] StoreError::Kind error_kind(int rc);

class Database;

/// A prepared statement owned by a Database. Bind parameters are 1-based.
class Statement {
 public:
  Statement(Database& db, std::string_view sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int index, std::int64_t value);
  Statement& bind(int index, double value);
  Statement& bind(int index, std::string_view text);
  Statement& bind_null(int index);
  Statement& bind(int index, const std::optional<std::int64_t>& value);
  Statement& bind(int index, const std::optional<std::string>& text);

  /// Advances: true when a row is available, false when done. Throws StoreError.
  bool step();
  /// step() that must finish without a row (INSERT, UPDATE, DELETE).
  void run();

  [[nodiscard]] bool is_null(int column) const;
  [[nodiscard]] std::int64_t integer(int column) const;
  [[nodiscard]] double real(int column) const;
  [[nodiscard]] std::string text(int column) const;
  [[nodiscard]] std::optional<std::int64_t> optional_integer(int column) const;
  [[nodiscard]] std::optional<std::string> optional_text(int column) const;

  /// Ready for the next use: reset, bindings cleared.
  void reset();

 private:
  Database& db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

/// One use of a cached statement; resets it when the use ends.
class Query {
 public:
  explicit Query(Statement& s) : s_(&s) {}
  ~Query() { s_->reset(); }
  Query(const Query&) = delete;
  Query& operator=(const Query&) = delete;
  Statement* operator->() const { return s_; }
  Statement& operator*() const { return *s_; }

 private:
  Statement* s_;
};

class Database {
 public:
  /// Opens `path` (":memory:" for a private in-memory database) with sqlite3_open_v2 flags.
  /// Throws StoreError.
  Database(std::string path, int flags);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  [[nodiscard]] sqlite3* handle() const { return db_; }
  [[nodiscard]] const std::string& path() const { return path_; }

  /// Runs SQL text (several statements allowed), no results. Throws StoreError.
  void exec(std::string_view sql);
  /// The first column of the first row of a query, as text (nullopt: no row or NULL).
  [[nodiscard]] std::optional<std::string> scalar_text(std::string_view sql);
  [[nodiscard]] std::int64_t scalar_integer(std::string_view sql);

  /// A cached prepared statement for `sql` (prepared on first use).
  [[nodiscard]] Query query(std::string_view sql);

  [[nodiscard]] std::int64_t last_insert_rowid() const;
  [[nodiscard]] int changes() const;

  /// Throws the StoreError for `rc`, naming the database and what was being done.
  [[noreturn]] void fail(int rc, std::string_view doing) const;

 private:
  std::string path_;
  sqlite3* db_ = nullptr;
  std::map<std::string, std::unique_ptr<Statement>, std::less<>> cache_;
};

/// BEGIN IMMEDIATE (takes the write lock at once) ... COMMIT; rolls back unless committed.
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Database& db_;
  bool open_ = true;
};

}  // namespace ehatune::server::detail::sqlite
