# A self-contained PostgreSQL 15 for the replicas, with its data on a persistent volume. For an
# external (managed) database, leave this file out and set `db` in configmap.yaml to its URI.
apiVersion: v1
kind: Service
metadata:
  name: ehatune-postgres
  labels:
    app.kubernetes.io/name: ehatune-postgres
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: ehatune-postgres
  ports:
    - name: postgres
      port: 5432
      targetPort: postgres
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: ehatune-postgres
  labels:
    app.kubernetes.io/name: ehatune-postgres
spec:
  serviceName: ehatune-postgres
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: ehatune-postgres
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ehatune-postgres
    spec:
      terminationGracePeriodSeconds: 60
      containers:
        - name: postgres
          image: postgres:15
          ports:
            - name: postgres
              containerPort: 5432
          env:
            - name: POSTGRES_USER
              value: ehatune
            - name: POSTGRES_DB
              value: ehatune
            - name: POSTGRES_PASSWORD
              valueFrom:
                secretKeyRef:
                  name: ehatune
                  key: db-password
            - name: PGDATA
              value: /var/lib/postgresql/data/pgdata
          readinessProbe:
            exec:
              command: ["pg_isready", "-U", "ehatune", "-d", "ehatune"]
            periodSeconds: 5
          livenessProbe:
            exec:
              command: ["pg_isready", "-U", "ehatune", "-d", "ehatune"]
            initialDelaySeconds: 30
            periodSeconds: 10
          resources:
            requests:
              cpu: 500m
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: data
              mountPath: /var/lib/postgresql/data
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 10Gi
