/* The SQL migrations of migrations/, embedded at build time (server/store/embed_migrations.cmake).
 * Entry i is file NNNN_name.sql number i+1, in order; the list ends with {0, 0}. */
#ifndef SRV_MIGRATIONS_H
#define SRV_MIGRATIONS_H
struct srv_migration { const char *name, *sql; };
extern const struct srv_migration srv_migrations[];
extern const int srv_nmigrations;
#endif
