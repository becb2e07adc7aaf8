# Bearer tokens of the API and the database password. Replace both values before applying
# (e.g. `openssl rand -hex 32`), or create the Secret with kubectl create secret generic.
apiVersion: v1
kind: Secret
metadata:
  name: ehatune
  labels:
    app.kubernetes.io/name: ehatune
type: Opaque
stringData:
  tokens: |
    replace-with-a-token-of-at-least-32-characters
  db-password: replace-with-the-database-password
