# The config file of every replica (README, "Many machines"). The database password and the
# bearer tokens are not here: they come from the Secret ehatune (secret.yaml).
apiVersion: v1
kind: ConfigMap
metadata:
  name: ehatune
  labels:
    app.kubernetes.io/name: ehatune
data:
  ehatune.conf: |
    host = 0.0.0.0
    port = 8080
    # Each replica runs up to this many jobs; the queue is the database's, shared by all.
    threads = 2
    max-running-jobs = 2
    queue-limit = 1000
    # The shared job store (postgres.yaml); the password comes from PGPASSWORD (the Secret).
    db = postgresql://ehatune@ehatune-postgres:5432/ehatune
    checkpoint-every = 1
    retention = 180d
    # A replica that dies loses its jobs to another one after this long.
    lease-seconds = 15
    auth-tokens = /etc/ehatune/secret/tokens
