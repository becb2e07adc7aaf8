# A node drain takes at most one replica at a time; its jobs move to the other two.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: ehatune
  labels:
    app.kubernetes.io/name: ehatune
spec:
  minAvailable: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: ehatune
