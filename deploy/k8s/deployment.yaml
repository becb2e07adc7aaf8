# Three replicas of `ehatune serve` on one PostgreSQL database: any replica takes submissions
# and answers for every job; each runs up to max-running-jobs of the shared queue.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ehatune
  labels:
    app.kubernetes.io/name: ehatune
spec:
  replicas: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: ehatune
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 1
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ehatune
    spec:
      # SIGTERM stops each running job between two iterations and leaves it to another replica
      # (its checkpoint is written first); one iteration of a paper job is well under a minute.
      terminationGracePeriodSeconds: 120
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: ehatune
          image: ehatune:latest
          imagePullPolicy: IfNotPresent
          args: ["serve", "--config", "/etc/ehatune/ehatune.conf"]
          ports:
            - name: http
              containerPort: 8080
          env:
            # The replica's id in the database (lease owner) and in /metrics: the pod's name.
            - name: EHATUNE_REPLICA_ID
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: PGPASSWORD
              valueFrom:
                secretKeyRef:
                  name: ehatune
                  key: db-password
          readinessProbe:
            # 503 while the database cannot be written (or the replica shuts down).
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: config
              mountPath: /etc/ehatune
              readOnly: true
            - name: secret
              mountPath: /etc/ehatune/secret
              readOnly: true
      volumes:
        - name: config
          configMap:
            name: ehatune
        - name: secret
          secret:
            secretName: ehatune
            items:
              - key: tokens
                path: tokens
