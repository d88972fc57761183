"""The networks the methods train, in torch (imported only here and only when a
network is built):

- :mod:`.wdcnn`: the WDCNN on raw windows or their envelope spectra, its training,
  checkpoints and batch-norm re-estimation;
- :mod:`.linemap_net`: the small network on line maps, one row a (window, channel,
  bearing);
- :mod:`.torch_data`: windows as torch datasets and loaders;
- :mod:`.weights`: saved weights read back, a failure said in one line.
"""
