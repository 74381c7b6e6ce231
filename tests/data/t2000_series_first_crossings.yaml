source: 'results/t2000/gains.yaml of commit 64875e9: a series schedule tuned with the
  window as first crossings, whose |T_outer| resurges past the inner bandwidth'
schedule:
- speed_kmh: 6.0
  kp1: 3.019603199
  ki1: 0.03408813169
  kp2: 0.2746177756
  ki2: 18.23239364
  tau_f_s: 0.7038217871
- speed_kmh: 8.0
  kp1: 2.861173643
  ki1: 0.01866074684
  kp2: 0.3681405315
  ki2: 20.05827694
  tau_f_s: 0.7832057313
- speed_kmh: 10.0
  kp1: 2.747510141
  ki1: 0.01033655289
  kp2: 0.4588809901
  ki2: 21.19792847
  tau_f_s: 0.8310901758
- speed_kmh: 12.0
  kp1: 2.647539678
  ki1: 0.005901638072
  kp2: 0.5323237
  ki2: 21.42048817
  tau_f_s: 0.8632167074
- speed_kmh: 14.0
  kp1: 2.49408887
  ki1: 0.003351902173
  kp2: 0.5975261528
  ki2: 19.85769295
  tau_f_s: 0.8770208937
- speed_kmh: 16.0
  kp1: 2.377752493
  ki1: 0.001880832152
  kp2: 0.6697408703
  ki2: 16.46088682
  tau_f_s: 0.8878416474
- speed_kmh: 18.0
  kp1: 2.29610336
  ki1: 0.001037865556
  kp2: 0.7093946192
  ki2: 15.13539615
  tau_f_s: 0.8699525014

