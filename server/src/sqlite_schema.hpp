#pragma once
// The job database's schema and its migrations. Version N is reached by applying migrations
// 1 .. N in order, each in one transaction together with its row in `schema_migrations`, so a
// migration is either wholly applied or not at all. A database names its application
// (`PRAGMA application_id`), so ehatune never migrates another program's database.

#include <cstdint>
#include <span>
#include <string_view>

#include "sqlite.hpp"

namespace ehatune::server::detail {

/// 'EHAT': the application id of an ehatune job database.
inline constexpr std::int32_t kApplicationId = 0x45484154;

struct Migration {
  int version;                   ///< 1, 2, ... without gaps
  std::string_view description;  ///< kept in schema_migrations
  std::string_view sql;          ///< statements run inside the migration's transaction
};

/// Every migration of this build, in order.
[[nodiscard]] std::span<const Migration> migrations();

/// The schema version of `db` (0 for a fresh database). Throws StoreError (incompatible) for a
/// database that is not ehatune's.
[[nodiscard]] int schema_version(sqlite::Database& db);

/// Brings `db` to the last of `list` (migrations() outside tests). Throws StoreError
/// (incompatible) when the database is newer than `list` knows, or not ehatune's; a failing
/// migration leaves the database at the version before it.
void migrate(sqlite::Database& db, std::span<const Migration> list);

}  // namespace ehatune::server::detail
