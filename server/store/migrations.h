/* The SQL migrations of migrations/sqlite and migrations/postgresql, embedded at build time
 * (server/store/embed_migrations.cmake). Entry i is file NNNN_name.sql number i+1, in
 * order; each list ends with {0, 0}; _n counts the files. */
#ifndef SRV_MIGRATIONS_H
#define SRV_MIGRATIONS_H
#include "db.h"
extern const srv_db_migration srv_migrations_sqlite[];
extern const int srv_migrations_sqlite_n;
extern const srv_db_migration srv_migrations_pg[];
extern const int srv_migrations_pg_n;
#endif
