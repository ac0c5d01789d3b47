#!/usr/bin/env bash
# Start Debian's PostgreSQL cluster on loopback and make a test role and database.
# Prints the SQLAlchemy URL of the test database on stdout (everything else goes to stderr).
set -euo pipefail
version=$(ls /usr/lib/postgresql | sort -n | tail -1)
if ! pg_lsclusters -h | grep -q "^$version main"; then
  pg_createcluster "$version" main >&2
fi
pg_ctlcluster "$version" main start >&2 2>/dev/null || true
for _ in $(seq 30); do pg_isready -h 127.0.0.1 -q && break; sleep 1; done
runuser -u postgres -- psql -q -h 127.0.0.1 -c "select 1" >/dev/null 2>&1 || true
runuser -u postgres -- psql -q -c "DO \$\$ BEGIN IF NOT EXISTS (SELECT FROM pg_roles WHERE rolname = 'morphevo') THEN CREATE ROLE morphevo LOGIN PASSWORD 'morphevo' CREATEDB; END IF; END \$\$;" >&2
runuser -u postgres -- psql -q -tc "SELECT 1 FROM pg_database WHERE datname = 'morphevo_test'" | grep -q 1 \
  || runuser -u postgres -- createdb -O morphevo morphevo_test >&2
echo "postgresql+psycopg://morphevo:morphevo@127.0.0.1:5432/morphevo_test"
